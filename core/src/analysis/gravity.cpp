// Self-weight: lumped rod volumes, the constant load, supports, and the loaded Newton solve
// (see weft/analysis/gravity.hpp).
#include "weft/analysis/gravity.hpp"

#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "weft/errors.hpp"
#include "weft/sim/equilibrium.hpp"

namespace weft::analysis {

Eigen::VectorXd lumpedVolume(const sim::WeaveModel& m) {
  Eigen::VectorXd vol = Eigen::VectorXd::Zero(m.numSimDofs());
  const int n = m.resolution();
  const double t = m.material().thickness;
  const auto& net = m.network();
  for (int s = 0; s < m.numSegments(); ++s) {
    const RibbonSegment& seg = net.segments()[s];
    const std::vector<double> rl = m.segmentRestLengths(s), w = m.edgeWidths(s);
    std::vector<double> edgeVol(n);
    for (int j = 0; j < n; ++j) edgeVol[j] = std::abs(rl[j]) * w[j] * t;
    // a terminal edge whose ribbon continues through the crossing belongs to both segments: half each
    const int endCrossing[2] = {seg.startCrossing, seg.endCrossing};
    const int endLabel[2] = {seg.startLabel, seg.endLabel};
    for (int e = 0; e < 2; ++e) {
      if (endCrossing[e] < 0 || !m.segmentEndIsJoint(s, e)) continue;
      const Crossing& c = net.crossings()[endCrossing[e]];
      if (c.incoming[endLabel[e]] >= 0 && c.outgoing[endLabel[e]] >= 0) edgeVol[e == 0 ? 0 : n - 1] *= 0.5;
    }
    std::vector<double> mv(n + 1, 0.0);
    for (int j = 0; j < n; ++j) {
      mv[j] += 0.5 * edgeVol[j];
      mv[j + 1] += 0.5 * edgeVol[j];
    }
    for (int v = 0; v <= n; ++v) {
      int dof = m.vertexDof(s, v);
      if (dof < 0) {
        const int e = v <= 1 ? 0 : 1;
        if (endCrossing[e] < 0) continue;  // cannot happen: only joint-driven vertices have no DoF
        dof = m.crossingDofOffset(endCrossing[e]);
      }
      vol.segment<3>(dof).array() += mv[v];
    }
  }
  return vol;
}

Eigen::VectorXd gravityForce(const sim::WeaveModel& m, double c, const Eigen::Vector3d& up) {
  const Eigen::VectorXd vol = lumpedVolume(m);
  const Eigen::Vector3d u = up.normalized();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(m.numSimDofs());
  auto put = [&](int dof) {
    if (dof >= 0) f.segment<3>(dof) = c * vol[dof] * u;  // V = c m z: dV/dx = +c m u
  };
  for (int s = 0; s < m.numSegments(); ++s)
    for (int v = 0; v <= m.resolution(); ++v) put(m.vertexDof(s, v));
  for (int k = 0; k < m.numCrossings(); ++k) put(m.crossingDofOffset(k));
  return f;
}

double gravityLoadPerVolume(double density, double mmPerUnit, double youngPa, double modelYoung) {
  const double metresPerUnit = mmPerUnit / 1000;
  return density * 9.80665 * metresPerUnit * modelYoung / youngPa;
}

std::vector<int> supportCrossings(const sim::WeaveModel& m, const std::string& spec, const Eigen::Vector3d& up,
                                  double band) {
  std::vector<int> out;
  const int nc = m.numCrossings();
  if (spec == "bottom" || spec == "top") {
    const Eigen::Vector3d u = up.normalized();
    double lo = 1e300, hi = -1e300;
    for (int s = 0; s < m.numSegments(); ++s)
      for (const auto& p : m.segmentPoints(s)) lo = std::min(lo, p.dot(u)), hi = std::max(hi, p.dot(u));
    if (nc == 0) return out;
    double clo = 1e300, chi = -1e300;
    for (int c = 0; c < nc; ++c) {
      const double h = m.crossingPosition(c).dot(u);
      clo = std::min(clo, h);
      chi = std::max(chi, h);
    }
    // the band, widened to hold at least 3 crossings (one or two pins leave the weave free to turn)
    std::vector<double> depth(nc);
    for (int c = 0; c < nc; ++c) {
      const double h = m.crossingPosition(c).dot(u);
      depth[c] = spec == "bottom" ? h - clo : chi - h;
    }
    std::vector<double> sorted = depth;
    std::sort(sorted.begin(), sorted.end());
    const double tol = std::max(band * (hi - lo), sorted[std::min(nc, 3) - 1]) * (1 + 1e-12);
    for (int c = 0; c < nc; ++c)
      if (depth[c] <= tol) out.push_back(c);
    return out;
  }
  if (spec.rfind("ids:", 0) == 0) {
    std::stringstream ss(spec.substr(4));
    for (std::string item; std::getline(ss, item, ',');) {
      char* end = nullptr;
      const long id = std::strtol(item.c_str(), &end, 10);
      if (item.empty() || *end != '\0') throw InputError("--support: '" + item + "' is not a crossing id");
      if (id < 0 || id >= nc)
        throw InputError("--support: no crossing " + item + " (the design has " + std::to_string(nc) + ")");
      out.push_back((int)id);
    }
    if (out.empty()) throw InputError("--support: ids: lists no crossing");
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }
  throw InputError("--support: expected bottom, top or ids:1,2,3, got '" + spec + "'");
}

std::vector<int> crossingPositionDofs(const sim::WeaveModel& m, const std::vector<int>& crossings) {
  std::vector<int> out;
  for (int c : crossings)
    for (int k = 0; k < 3; ++k) out.push_back(m.crossingDofOffset(c) + k);
  return out;
}

LoadedSolveResult solveLoadedEquilibrium(sim::WeaveModel& m, const Eigen::VectorXd& f, const LoadedSolveOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  LoadedSolveResult res;
  const int N = m.numSimDofs();
  std::vector<char> fixed(N, 0);
  for (int i : o.fixedVariables)
    if (i >= 0 && i < N) fixed[i] = 1;
  auto freeNorm = [&](const Eigen::VectorXd& v) {
    double s = 0;
    for (int i = 0; i < N; ++i)
      if (!fixed[i]) s += v[i] * v[i];
    return std::sqrt(s);
  };
  res.loadNorm = freeNorm(f);
  const double tol = std::max(o.relativeTolerance * res.loadNorm, 1e-300);
  const Eigen::VectorXd M = m.lumpedMassDiagonal();
  sim::SymmetricSolver solver(sim::LinearSolverKind::Auto);
  Eigen::VectorXd g;
  Eigen::SparseMatrix<double> H;
  std::vector<int> diagSlot;
  double tau = 0;
  std::vector<double> history;
  auto total = [&]() { return m.energy() + f.dot(m.getDoFs()); };
  res.status = "iteration limit";
  for (int it = 0; it <= o.maxIterations; ++it) {
    m.updateSourceFrames();
    m.derivativesXX(g, H);
    g += f;
    for (int i = 0; i < N; ++i)
      if (fixed[i]) g[i] = 0;
    res.gradientNorm = g.norm();
    res.iterations = it;
    if (res.gradientNorm <= tol) {
      res.converged = true;
      res.status = "converged";
      break;
    }
    // the gradient's rounding floor (eps x the internal forces) can lie above tol x |f| for a light
    // load on a stressed weave: stalled Newton steps below 1e-3 |f| count as converged
    history.push_back(res.gradientNorm);
    const size_t h = history.size();
    if (h >= 3 && res.gradientNorm <= 1e-3 * res.loadNorm && history[h - 1] > 0.5 * history[h - 3]) {
      res.converged = true;
      res.status = "converged (gradient at rounding level)";
      break;
    }
    if (it == o.maxIterations) break;
    // fixed DoFs become identity rows; then shift by tau scale M until positive definite
    for (int col = 0; col < H.outerSize(); ++col)
      for (Eigen::SparseMatrix<double>::InnerIterator itH(H, col); itH; ++itH)
        if (fixed[itH.row()] || fixed[itH.col()]) itH.valueRef() = itH.row() == itH.col() ? 1.0 : 0.0;
    if (diagSlot.empty()) {
      diagSlot.resize(N);
      for (int c = 0; c < N; ++c) {
        const int* inner = H.innerIndexPtr();
        const int b = H.outerIndexPtr()[c], e = H.outerIndexPtr()[c + 1];
        diagSlot[c] = int(std::lower_bound(inner + b, inner + e, c) - inner);
      }
    }
    Eigen::VectorXd base(N);
    for (int c = 0; c < N; ++c) base[c] = H.valuePtr()[diagSlot[c]];
    const double scale = std::max(base.cwiseAbs().maxCoeff() / M.maxCoeff(), 1e-300);
    tau = tau > 0 ? tau / 4 : 0;
    bool ok = false;
    for (int attempt = 0; attempt < 60; ++attempt) {
      for (int c = 0; c < N; ++c) H.valuePtr()[diagSlot[c]] = base[c] + (fixed[c] ? 0.0 : tau * scale * M[c]);
      ++res.factorizations;
      if (solver.factorize(H)) {
        ok = true;
        break;
      }
      tau = tau > 0 ? 4 * tau : 1e-10;
    }
    if (!ok) {
      res.status = "factorisation failed";
      break;
    }
    Eigen::VectorXd d = -solver.solve(g);
    for (int i = 0; i < N; ++i)
      if (fixed[i]) d[i] = 0;
    const Eigen::VectorXd x0 = m.getDoFs();
    const double e0 = total(), slope = g.dot(d);
    double alpha = 1;
    bool accepted = false;
    for (int k = 0; k < 30; ++k, alpha *= 0.5) {
      m.setDoFs(x0 + alpha * d);
      const double e1 = total();
      if (e1 <= e0 + 1e-4 * alpha * slope) {
        accepted = true;
        break;
      }
      // at the precision of the energy: accept a full step that lowers the gradient
      if (k == 0 && std::abs(e1 - e0) <= 1e-13 * std::abs(e0)) {
        Eigen::VectorXd g1 = m.gradientX() + f;
        for (int i = 0; i < N; ++i)
          if (fixed[i]) g1[i] = 0;
        if (g1.norm() < res.gradientNorm) {
          accepted = true;
          break;
        }
      }
    }
    if (!accepted) {
      m.setDoFs(x0);
      res.status = "line search failed";
      break;
    }
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

std::vector<double> vertexDisplacements(const sim::WeaveModel& a, const sim::WeaveModel& b) {
  std::vector<double> out;
  for (int s = 0; s < a.numSegments(); ++s) {
    const auto& P = a.segmentPoints(s);
    const auto& Q = b.segmentPoints(s);
    for (size_t v = 0; v < P.size(); ++v) out.push_back((Q[v] - P[v]).norm());
  }
  return out;
}

}  // namespace weft::analysis
