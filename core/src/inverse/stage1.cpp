// Stage I (reference-notes.md §6) and the design initialisation of §6.1.
// Newton on z = [x; p] with the Hessian modified as H + tau M until it factorises (Nocedal & Wright's
// "Cholesky with added multiple"). M: the authors' mass metric, switched to the Hessian diagonal
// once it has frozen the design (Stage1Options::metric; docs/inverse.md "Stage I").
#include <Eigen/Geometry>
#include <chrono>
#include <algorithm>
#include <cmath>
#include <limits>

#include "weft/inverse/regularization.hpp"
#include "weft/inverse/stages.hpp"

namespace weft::inverse {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
}  // namespace

void initializeDesignFromSurface(sim::WeaveModel& model, const SurfaceQuery& surface) {
  const int n = model.resolution();
  Eigen::VectorXd p = model.getDesign();
  for (int s = 0; s < model.numSegments(); ++s) {
    const auto& pts = model.segmentPoints(s);
    const auto d2 = model.segmentNormals(s);
    std::vector<Eigen::Vector3d> q(pts.size()), nrm(pts.size());
    for (size_t k = 0; k < pts.size(); ++k) {
      ClosestPoint cp = surface.closest(pts[k]);
      q[k] = cp.point;
      const auto& M = surface.mesh();
      Eigen::Vector3d a = M.V.row(M.F(cp.face, 0)), b = M.V.row(M.F(cp.face, 1)), c = M.V.row(M.F(cp.face, 2));
      nrm[k] = (b - a).cross(c - a).normalized();
    }
    double L = 0;
    std::vector<double> rl(n);
    for (int e = 0; e < n; ++e) { rl[e] = (q[e + 1] - q[e]).norm(); L += rl[e]; }
    L -= 0.5 * (rl[0] + rl[n - 1]);
    if (L > 0 && std::isfinite(L)) p[model.restLengthIndex(s)] = L;
    for (int k = 1; k <= n - 1; ++k) {
      Eigen::Vector3d e0 = q[k] - q[k - 1], e1 = q[k + 1] - q[k];
      double den = e0.norm() * e1.norm() + e0.dot(e1);
      if (!(den > 1e-300)) continue;
      Eigen::Vector3d kb = 2.0 * e0.cross(e1) / den;
      Eigen::Vector3d ref = (d2[k - 1] + d2[k]).normalized();
      Eigen::Vector3d nk = nrm[k].dot(ref) < 0 ? Eigen::Vector3d(-nrm[k]) : nrm[k];
      double kappa = kb.dot(nk);
      if (std::isfinite(kappa)) p[model.restKappaIndex(s, k)] = kappa;
    }
  }
  model.setDesign(p);
}

StageResult runStage1(sim::WeaveModel& model, const Stage1Options& o, const IterationCallback& callback,
                      Progress* progress) {
  const auto t0 = Clock::now();
  StageResult res;
  const int nx = model.numSimDofs(), np = model.numDesignDofs(), N = nx + np;
  const sim::AttractionSettings savedAttraction = model.attraction();
  model.setAttractionWeight(0.0);  // stage I: elastic energy only
  if (o.straight) {
    Eigen::VectorXd p = model.getDesign();
    for (int s = 0; s < model.numSegments(); ++s)
      for (int i = 1; i < model.resolution(); ++i) p[model.restKappaIndex(s, i)] = 0;
    model.setDesign(p);
  }
  DesignRegularization reg(model, false);

  double E0 = model.elasticEnergy();
  if (!(E0 > 1e-300) || !std::isfinite(E0)) E0 = 1.0;
  double l0 = reg.restLengthSum(model.getDesign());
  if (!(l0 > 0)) l0 = 1.0;
  const double rw = o.restLengthWeight / l0, sw = o.smoothingWeight;

  // fixed variables and lower bounds on z = [x; p]
  std::vector<char> fixed(N, 0);
  for (int c = 0; c < model.numCrossings(); ++c)
    for (int k = 0; k < 3; ++k) fixed[model.crossingDofOffset(c) + k] = 1;
  for (int i : o.extraFixedDofs) if (i >= 0 && i < nx) fixed[i] = 1;
  if (o.straight)
    for (int s = 0; s < model.numSegments(); ++s)
      for (int i = 1; i < model.resolution(); ++i) fixed[nx + model.restKappaIndex(s, i)] = 1;
  Eigen::VectorXd lower = Eigen::VectorXd::Constant(N, -std::numeric_limits<double>::infinity());
  const double lb = o.lengthBoundFactor * model.initialMinRestLength();
  for (int i : model.terminalLengthDofs()) lower[i] = lb;
  for (int s = 0; s < model.numSegments(); ++s) lower[nx + model.restLengthIndex(s)] = lb;

  auto objective = [&](double* elastic, double* rl, double* sm) {
    const Eigen::VectorXd& p = model.getDesign();
    double e = model.elasticEnergy() / E0, r = rw * reg.restLengthSum(p), s = sw * reg.smoothing(p);
    if (elastic) *elastic = e;
    if (rl) *rl = r;
    if (sm) *sm = s;
    return e + r + s;
  };
  auto setZ = [&](const Eigen::VectorXd& z) {
    model.setDoFs(z.head(nx));
    model.setDesign(z.tail(np));
  };

  Eigen::VectorXd mass(N);
  mass.head(nx) = model.lumpedMassDiagonal();
  double charLength = std::numeric_limits<double>::infinity();
  for (int s = 0; s < model.numSegments(); ++s) charLength = std::min(charLength, model.getDesign()[model.restLengthIndex(s)]);
  mass.tail(np).setConstant(std::isfinite(charLength) ? charLength : 1.0);
  const double massMax = mass.cwiseAbs().maxCoeff() > 0 ? mass.cwiseAbs().maxCoeff() : 1.0;

  // Auto: the equilibrium's rule (our supernodal LL^T below autoCholmodMinSize): on the stage-I
  // Hessians too it beats CHOLMOD and the LDL^T with the same iterations and objective (benchmark:
  // weft bench design --stages 1 --solver cholmod|ldlt|supernodal, CPU seconds; docs/sim.md §6).
  sim::LinearSolverKind kind = o.solver;
  if (kind == sim::LinearSolverKind::Auto)
    kind = N >= sim::EquilibriumOptions().autoCholmodMinSize ? sim::LinearSolverKind::Cholmod
                                                             : sim::LinearSolverKind::Supernodal;
  sim::SymmetricSolver solver(kind);
  // The Newton matrix [xx xp; . pp] / E0 + smoothing + diagonal, upper triangle: its pattern (the
  // model's full Hessian, the smoothing pairs and the diagonal) is built once, then every
  // iteration only writes values through fixed slot maps (no triplets, no allocation).
  Eigen::SparseMatrix<double> Hf, H;
  std::vector<int> hfSlot, smSlot, diagSlot;
  std::vector<Eigen::Triplet<double>> smooth;
  reg.smoothingHessianTriplets(smooth, sw, nx);
  std::vector<double> diagBase(N);
  double tau = 0;
  int it = 0;
  bool diagonalMetric = o.metric == Stage1Options::Metric::HessianDiagonal;
  int frozenRun = 0, switchedAt = -1;
  for (; it < o.maxIterations; ++it) {
    if (progress && progress->cancelled()) throw Cancelled();
    model.updateSourceFrames();
    Eigen::VectorXd z(N);
    z << model.getDoFs(), model.getDesign();
    Eigen::VectorXd gx, gp;
    model.gradient(gx, &gp);
    Eigen::VectorXd g(N);
    g << gx / E0, gp / E0;
    Eigen::VectorXd gpReg = Eigen::VectorXd::Zero(np);
    reg.restLengthSumGradient(gpReg, rw);
    reg.smoothingGradient(model.getDesign(), gpReg, sw);
    g.tail(np) += gpReg;
    if (!g.allFinite()) { res.status = "non-finite gradient"; break; }
    std::vector<char> active(N, 1);
    for (int i = 0; i < N; ++i)
      if (fixed[i] || (z[i] <= lower[i] + 1e-15 * std::max(1.0, std::abs(lower[i])) && g[i] > 0)) active[i] = 0;
    double gn2 = 0;
    for (int i = 0; i < N; ++i) if (active[i]) gn2 += g[i] * g[i];
    double el, rl, sm;
    const double F = objective(&el, &rl, &sm);
    if (callback) {
      IterationRecord r;
      r.stage = "1"; r.phase = "joint"; r.iteration = it; r.seconds = since(t0);
      r.objective = F; r.elastic = el; r.regularization = rl; r.smoothing = sm; r.gradientNorm = std::sqrt(gn2);
      callback(r);
    }
    if (progress) progress->report("stage 1", -1, "iteration " + std::to_string(it) + ", |g| " + std::to_string(std::sqrt(gn2)));
    if (std::sqrt(gn2) < o.gradientTolerance) { res.converged = true; res.status = "converged"; break; }

    model.hessianFull(Hf);
    if (hfSlot.empty()) {
      // the combined pattern, once, and where each contribution lands in its value array
      std::vector<Eigen::Triplet<double>> trip;
      trip.reserve(Hf.nonZeros() + smooth.size() + N);
      for (int k = 0; k < Hf.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator itr(Hf, k); itr; ++itr)
          trip.emplace_back(std::min((int)itr.row(), k), std::max((int)itr.row(), k), 0.0);
      for (auto& t : smooth) trip.emplace_back(std::min(t.row(), t.col()), std::max(t.row(), t.col()), 0.0);
      for (int i = 0; i < N; ++i) trip.emplace_back(i, i, 0.0);
      H.resize(N, N);
      H.setFromTriplets(trip.begin(), trip.end());
      H.makeCompressed();
      auto slot = [&](int r, int c) {
        if (r > c) std::swap(r, c);
        const int* b = H.innerIndexPtr() + H.outerIndexPtr()[c];
        const int* e = H.innerIndexPtr() + H.outerIndexPtr()[c + 1];
        return int(std::lower_bound(b, e, r) - H.innerIndexPtr());
      };
      for (int k = 0; k < Hf.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator itr(Hf, k); itr; ++itr) hfSlot.push_back(slot((int)itr.row(), k));
      for (auto& t : smooth) smSlot.push_back(slot(t.row(), t.col()));
      for (int i = 0; i < N; ++i) diagSlot.push_back(slot(i, i));
    }
    double* hv = H.valuePtr();
    std::fill(hv, hv + H.nonZeros(), 0.0);
    {
      size_t q = 0;
      for (int k = 0; k < Hf.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator itr(Hf, k); itr; ++itr, ++q)
          if (active[itr.row()] && active[k]) hv[hfSlot[q]] += itr.value() / E0;
      for (size_t t = 0; t < smooth.size(); ++t)
        if (active[smooth[t].row()] && active[smooth[t].col()]) hv[smSlot[t]] += smooth[t].value();
      for (int i = 0; i < N; ++i) {
        if (!active[i]) hv[diagSlot[i]] = 1.0;  // a frozen variable: identity row
        diagBase[i] = hv[diagSlot[i]];
      }
    }
    double hmax = 0;
    for (int i = 0; i < N; ++i) hmax = std::max(hmax, std::abs(diagBase[i]));
    double scale = (hmax > 0 ? hmax : 1.0) / massMax;
    if (diagonalMetric) {
      // every variable shifted by tau times its own curvature (a floor for the rare zero diagonal)
      scale = 1.0;
      for (int i = 0; i < N; ++i) mass[i] = std::max(std::abs(diagBase[i]), 1e-8 * (hmax > 0 ? hmax : 1.0));
    }
    // Cholesky with added multiple of the metric.
    tau = tau > 0 ? tau / 4 : 0;
    bool ok = false;
    for (int attempt = 0; attempt < 60; ++attempt) {
      for (int i = 0; i < N; ++i)
        hv[diagSlot[i]] = active[i] ? diagBase[i] + tau * scale * mass[i] : 1.0;
      if (solver.factorize(H)) { ok = true; break; }
      tau = std::max(4 * tau, 1e-8);
    }
    if (!ok) { res.status = "Hessian modification failed"; break; }
    if (o.metric == Stage1Options::Metric::Auto && !diagonalMetric) {
      // has the mass metric's shift frozen the design? (damping of the p block by the shift)
      double pd = 0, pm = 0;
      for (int i = nx; i < N; ++i)
        if (active[i]) { pd = std::max(pd, std::abs(diagBase[i])); pm = std::max(pm, mass[i]); }
      const bool frozen = pd > 0 && tau * scale * pm > o.frozenDesignDamping * pd;
      frozenRun = frozen ? frozenRun + 1 : 0;
      if (frozenRun >= o.frozenDesignIterations) {
        diagonalMetric = true;  // from the next iteration on, its shift from zero
        switchedAt = it;
        tau = 0;
      }
    }
    Eigen::VectorXd rhs = -g;
    for (int i = 0; i < N; ++i) if (!active[i]) rhs[i] = 0;
    Eigen::VectorXd d = solver.solve(rhs);
    if (!d.allFinite()) { res.status = "linear solve failed"; break; }
    for (int i = 0; i < N; ++i) if (!active[i]) d[i] = 0;
    double slope = g.dot(d);
    if (slope >= 0) { d = rhs; slope = g.dot(d); }
    // Backtracking Armijo line search with projection onto the bounds.
    double alpha = 1.0;
    bool accepted = false;
    for (int bt = 0; bt < 30; ++bt) {
      Eigen::VectorXd zn = (z + alpha * d).cwiseMax(lower);
      setZ(zn);
      double Fn = objective(nullptr, nullptr, nullptr);
      if (std::isfinite(Fn) && Fn <= F + 1e-4 * alpha * slope) { accepted = true; break; }
      alpha *= 0.5;
    }
    if (!accepted) {
      setZ(z);
      res.status = "line search failed";
      break;
    }
  }
  if (it >= o.maxIterations && res.status.empty()) res.status = "iteration limit";
  if (switchedAt >= 0)
    res.status += "; metric: Hessian diagonal from iteration " + std::to_string(switchedAt + 1) +
                  " (the mass metric's shift had frozen the design for " + std::to_string(o.frozenDesignIterations) +
                  " iterations)";
  res.iterations = it;
  res.objective = objective(nullptr, nullptr, nullptr);
  res.seconds = since(t0);
  model.setAttractionWeight(savedAttraction.weight);
  return res;
}

}  // namespace weft::inverse
