// Central-difference derivative checks shared by the simulation tests (test_sim_*.cpp).
// A check passes when the derivative is non-zero, the relative error at the best step is below
// the tolerance, and somewhere in the truncation-dominated regime halving h divides the error by
// about 4 (O(h^2)).
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "weft/mesh_io.hpp"
#include "weft/sim/weave_model.hpp"

namespace weft::test {

// Small networks shared by the simulation suites: a planar-ish nx x ny grid (valences 2-4, open
// ribbons) and a periodic m x k grid on a torus (valence 4, closed rings), both validated.
inline weft::WeaveGraph gridGraph(int nx, int ny) {
  weft::WeaveGraph g;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      g.nodes.emplace_back(0.3 * i, 0.3 * j, 0.05 * std::sin(1.3 * i) * std::cos(0.7 * j));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (i + 1 < nx) g.edges.push_back({{j * nx + i, j * nx + i + 1}});
      if (j + 1 < ny) g.edges.push_back({{j * nx + i, (j + 1) * nx + i}});
    }
  weft::validateAndMergeGraph(g, "grid");
  return g;
}

inline weft::WeaveGraph torusGraph(int m, int k) {
  const double pi = 3.14159265358979323846;
  weft::WeaveGraph g;
  const double R = 1.0, r = 0.45;
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < m; ++i) {
      const double u = 2 * pi * i / m, v = 2 * pi * j / k;
      g.nodes.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < m; ++i) {
      g.edges.push_back({{j * m + i, j * m + (i + 1) % m}});
      g.edges.push_back({{j * m + i, ((j + 1) % k) * m + i}});
    }
  weft::validateAndMergeGraph(g, "torus");
  return g;
}

inline weft::sim::WeaveMaterial material(double width) {
  weft::sim::WeaveMaterial m;
  m.width = width;
  m.thickness = 0.07 * width;
  return m;
}

struct FdResult {
  double analytic = 0;   // norm of the analytic directional derivative
  double bestError = 1;  // relative
  bool secondOrder = false;
  std::string describe() const {
    return "|analytic| = " + std::to_string(analytic) + ", best relative error = " + std::to_string(bestError) +
           (secondOrder ? ", O(h^2) seen" : ", O(h^2) NOT seen");
  }
};

// f: R^n -> R^m evaluated along x + h u. `analytic` is the derivative along u (m values).
inline FdResult fdCheck(const std::function<Eigen::VectorXd(double)>& f, const Eigen::VectorXd& analytic,
                        double h0 = 1e-2, int levels = 14) {
  FdResult r;
  r.analytic = analytic.norm();
  std::vector<double> err;
  for (int k = 0; k < levels; ++k) {
    const double h = h0 * std::pow(0.5, k);
    const Eigen::VectorXd fd = (f(h) - f(-h)) / (2 * h);
    err.push_back((fd - analytic).norm() / std::max(r.analytic, 1e-300));
  }
  r.bestError = *std::min_element(err.begin(), err.end());
  for (int k = 0; k + 1 < levels; ++k) {
    // truncation-dominated: error well above the best (rounding) error
    if (err[k] < 1e-14 || err[k] < 30 * r.bestError) continue;
    const double ratio = err[k] / err[k + 1];
    if (ratio > 3.0 && ratio < 5.0) r.secondOrder = true;
  }
  return r;
}

// Relative errors |(J(h) - J(-h)) / 2h - exact| / |exact| for h = h0, h0/2, ... (`levels` of
// them): the scalar checks of adjoint gradients along one direction (J(h) = the objective at the
// equilibrium of p + h d, exact = g . d).
inline std::vector<double> centralDifferenceErrors(const std::function<double(double)>& J, double exact,
                                                   double h0 = 1e-2, int levels = 9) {
  std::vector<double> err;
  for (int k = 0; k < levels; ++k) {
    const double h = h0 * std::pow(0.5, k);
    err.push_back(std::abs((J(h) - J(-h)) / (2 * h) - exact) / std::abs(exact));
  }
  return err;
}

inline std::string joined(const std::vector<double>& v) {
  std::string s;
  for (double x : v) s += std::to_string(x) + " ";
  return s;
}

inline Eigen::VectorXd scalarVec(double v) {
  Eigen::VectorXd r(1);
  r[0] = v;
  return r;
}

// Random design and state perturbations (rest curvatures +- amp, rest lengths +-5%; positions and
// thetas +- amp, joint rotations +- 2 amp, terminal lengths +-20%) for derivative checks away from
// equilibrium.
inline void perturbDesign(weft::sim::WeaveModel& model, std::mt19937& rng, double amp) {
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd p = model.getDesign();
  for (int s = 0; s < model.numSegments(); ++s) {
    for (int i = 1; i < model.resolution(); ++i) p[model.restKappaIndex(s, i)] += amp * U(rng);
    p[model.restLengthIndex(s)] *= 1 + 0.05 * U(rng);
  }
  model.setDesign(p);
}

inline void perturbState(weft::sim::WeaveModel& model, std::mt19937& rng, double amp) {
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd x = model.getDoFs();
  for (int i = 0; i < x.size(); ++i) x[i] += amp * U(rng);
  for (int c = 0; c < model.numCrossings(); ++c) {
    const int o = model.crossingDofOffset(c);
    for (int d = 3; d < 6; ++d) x[o + d] += 2 * amp * U(rng);
    x[o + 7] *= 1 + 0.2 * U(rng);
    x[o + 8] *= 1 + 0.2 * U(rng);
  }
  model.setDoFs(x);
}

}  // namespace weft::test
