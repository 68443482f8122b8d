// Central-difference derivative checks shared by the simulation tests (test_sim_*.cpp).
// A check passes when the derivative is non-zero, the relative error at the best step is below
// the tolerance, and somewhere in the truncation-dominated regime halving h divides the error by
// about 4 (O(h^2)).
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace weft::test {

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

inline Eigen::VectorXd scalarVec(double v) {
  Eigen::VectorXd r(1);
  r[0] = v;
  return r;
}

}  // namespace weft::test
