// Stage II: design optimisation at equilibrium with adjoint gradients (reference-notes.md §7).
#include <nlopt.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "design_phase.hpp"
#include "weft/inverse/regularization.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/metrics.hpp"

namespace weft::inverse {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::vector<Eigen::Vector3d> allRodPoints(const sim::WeaveModel& m) {
  std::vector<Eigen::Vector3d> out;
  for (int s = 0; s < m.numSegments(); ++s)
    for (auto& p : m.segmentPoints(s)) out.push_back(p);
  return out;
}

double bboxDiagonal(const std::vector<Eigen::Vector3d>& pts) {
  if (pts.empty()) return 1;
  Eigen::Vector3d lo = pts[0], hi = pts[0];
  for (auto& p : pts) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  double d = (hi - lo).norm();
  return d > 0 ? d : 1;
}

// Upper-triangle Hessian with fixed rows/columns replaced by identity (pattern kept).
void pinRows(Eigen::SparseMatrix<double>& H, const std::vector<char>& fixed) {
  for (int k = 0; k < H.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(H, k); it; ++it)
      if (fixed[it.row()] || fixed[it.col()]) it.valueRef() = it.row() == it.col() ? 1.0 : 0.0;
}

}  // namespace

DesignObjective::DesignObjective(const sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                                 const std::vector<Eigen::Vector3d>& crossingTargets, const Stage2Options& o)
    : m_surface(std::move(surface)), m_targets(crossingTargets) {
  m_reg = std::make_shared<DesignRegularization>(model, true);
  const int n = model.resolution();
  for (int s = 0; s < model.numSegments(); ++s)
    for (int v = 0; v <= n; ++v)
      if (model.vertexDof(s, v) >= 0) {
        m_samples.push_back({s, v});
        m_sampleDof.push_back(model.vertexDof(s, v));
      }
  const int J = model.numCrossings();
  std::vector<char> feature(J, 0);
  for (int c : o.featureCrossings) if (c >= 0 && c < J) feature[c] = 1;
  // as the authors' scaleJointWeights (and the equilibrium's attraction, WeaveModel): once feature
  // weighting is on, the valence-2 crossings (boundary corners) are features too
  if (o.featureMultiplier != 1.0 || !o.featureCrossings.empty())
    for (int c = 0; c < J; ++c)
      if (model.network().crossings()[c].valence == 2) feature[c] = 1;
  int nF = 0;
  for (char f : feature) nF += f;
  const double mult = o.featureMultiplier > 0 ? o.featureMultiplier : 1.0;
  const double denom = 3.0 * (nF * mult + (J - nF));
  m_crossingWeight.resize(J);
  for (int c = 0; c < J; ++c) m_crossingWeight[c] = o.jointWeight * (feature[c] ? mult : 1.0) / std::max(denom, 1.0);
  m_sampleWeight = m_samples.empty() ? 0 : (1.0 - o.jointWeight) / (3.0 * (double)m_samples.size());
  m_E0 = model.energy();
  if (!(m_E0 > 1e-300) || !std::isfinite(m_E0)) m_E0 = 1;
  m_l0 = bboxDiagonal(allRodPoints(model));
  m_rl0 = m_reg->restLengthSum(model.getDesign());
  if (!(m_rl0 > 0)) m_rl0 = 1;
  m_targetWeight = o.targetWeight;
  m_restLengthWeight = o.restLengthWeight;
  m_smoothingWeight = o.smoothingWeight;
  // Gauss-Newton data: the crossing term 1/2 w |y - node|^2 has the Hessian w I
  m_crossingDiag = Eigen::VectorXd::Zero(model.numSimDofs());
  for (int c = 0; c < J; ++c) m_crossingDiag.segment<3>(model.crossingDofOffset(c)).array() += m_crossingWeight[c];
  std::vector<Eigen::Triplet<double>> st;
  m_reg->smoothingHessianTriplets(st, 1.0, 0);
  m_smoothHess.resize(model.numDesignDofs(), model.numDesignDofs());
  m_smoothHess.setFromTriplets(st.begin(), st.end());
}

void DesignObjective::setSampleWeights(std::vector<double> weights) {
  if (!weights.empty() && weights.size() != m_samples.size())
    throw std::invalid_argument("DesignObjective::setSampleWeights: one weight per centreline sample");
  for (double w : weights)
    if (!(w >= 0) || !std::isfinite(w)) throw std::invalid_argument("DesignObjective::setSampleWeights: weights must be finite and >= 0");
  m_sampleScale = std::move(weights);
}

DesignObjectiveParts DesignObjective::evaluate(const sim::WeaveModel& model, Eigen::VectorXd* gx,
                                               Eigen::VectorXd* gp) const {
  DesignObjectiveParts parts;
  const Eigen::VectorXd& p = model.getDesign();
  parts.elastic = m_elasticWeight * model.energy() / m_E0;
  const double bt = m_targetWeight / (m_l0 * m_l0);
  double T = 0;
  std::vector<Eigen::Vector3d> pts(m_samples.size());
  for (size_t i = 0; i < m_samples.size(); ++i) pts[i] = model.segmentPoints(m_samples[i].first)[m_samples[i].second];
  std::vector<ClosestPoint> cp = m_surface ? m_surface->closest(pts) : std::vector<ClosestPoint>();
  for (size_t i = 0; i < pts.size() && m_surface; ++i) T += 0.5 * sampleWeight(i) * (pts[i] - cp[i].point).squaredNorm();
  for (int c = 0; c < model.numCrossings(); ++c)
    T += 0.5 * m_crossingWeight[c] * (model.crossingPosition(c) - m_targets[c]).squaredNorm();
  parts.target = bt * T;
  parts.restLength = m_restLengthWeight / m_rl0 * m_reg->restLengthSum(p);
  parts.smoothing = m_smoothingWeight * m_reg->smoothing(p);
  const bool withContact = m_contact && m_contactWeight != 0;
  Eigen::VectorXd ccx, ccp;
  if (withContact)
    parts.contact = m_contactWeight * m_contact->evaluate(model, gx ? &ccx : nullptr, gp ? &ccp : nullptr);
  if (gx || gp) {
    Eigen::VectorXd ex, ep;
    model.gradient(ex, &ep);
    if (gx) {
      *gx = (m_elasticWeight / m_E0) * ex;
      if (withContact) *gx += m_contactWeight * ccx;
      // envelope theorem: d/dx 1/2 |x - P(x)|^2 = x - P(x)
      for (size_t i = 0; i < pts.size() && m_surface; ++i) {
        int d = model.vertexDof(m_samples[i].first, m_samples[i].second);
        gx->segment<3>(d) += bt * sampleWeight(i) * (pts[i] - cp[i].point);
      }
      for (int c = 0; c < model.numCrossings(); ++c)
        gx->segment<3>(model.crossingDofOffset(c)) += bt * m_crossingWeight[c] * (model.crossingPosition(c) - m_targets[c]);
    }
    if (gp) {
      *gp = (m_elasticWeight / m_E0) * ep;
      if (withContact) *gp += m_contactWeight * ccp;
      m_reg->restLengthSumGradient(*gp, m_restLengthWeight / m_rl0);
      m_reg->smoothingGradient(p, *gp, m_smoothingWeight);
    }
  }
  return parts;
}

Eigen::VectorXd DesignObjective::adjointGradient(sim::WeaveModel& model, DesignObjectiveParts* parts,
                                                 const std::vector<int>& fixedDofs) const {
  model.updateSourceFrames();
  Eigen::VectorXd gx, gp;
  DesignObjectiveParts pr = evaluate(model, &gx, &gp);
  if (parts) *parts = pr;
  if (m_surface) {
    // d2/dx2 of 1/2 |x - P(x)|^2 = I - dP/dx (for the Gauss-Newton product)
    std::vector<Eigen::Vector3d> pts(m_samples.size());
    for (size_t i = 0; i < m_samples.size(); ++i) pts[i] = model.segmentPoints(m_samples[i].first)[m_samples[i].second];
    std::vector<ClosestPoint> cp = m_surface->closest(pts);
    m_sampleHess.resize(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d& u = cp[i].direction;
      Eigen::Matrix3d Hs = Eigen::Matrix3d::Identity();
      if (cp[i].featureDim == 2) Hs = u * u.transpose();
      else if (cp[i].featureDim == 1) Hs -= u * u.transpose();
      m_sampleHess[i] = sampleWeight(i) * Hs;
    }
  }
  sim::HessianBlocks& blocks = m_blocks;
  model.hessian(blocks);
  std::vector<char> fixed(model.numSimDofs(), 0);
  for (int i : fixedDofs) fixed[i] = 1;
  m_fixed = fixedDofs;
  pinRows(blocks.xx, fixed);
  for (int i : fixedDofs) gx[i] = 0;
  if (!m_solver)
    // The same simulation Hessian the equilibrium solver factorises, so the same size rule (our
    // supernodal LL^T with AMD measured fastest on the reference models' Hessians up to 79k DoFs).
    m_solver = std::make_unique<sim::SymmetricSolver>(
        model.numSimDofs() >= sim::EquilibriumOptions().autoCholmodMinSize ? sim::LinearSolverKind::Cholmod
                                                                           : sim::LinearSolverKind::Supernodal);
  sim::SymmetricSolver& solver = *m_solver;
  m_factorised = false;
  Eigen::SparseMatrix<double>& H = blocks.xx;
  bool ok = solver.factorize(H);
  m_lastShifted = !ok;
  if (!ok) {
    Eigen::VectorXd M = model.lumpedMassDiagonal();
    double hmax = 0;
    for (int k = 0; k < H.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(H, k); it; ++it)
        if (it.row() == it.col()) hmax = std::max(hmax, std::abs(it.value()));
    double scale = hmax / std::max(M.maxCoeff(), 1e-300);
    // the adjoint uses the shifted matrix when H is indefinite (as the authors' code does)
    double applied = 0;
    for (double tau = 1e-8; tau < 1e8 && !ok; tau *= 4) {
      for (int k = 0; k < H.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator it(H, k); it; ++it)
          if (it.row() == it.col() && !fixed[it.row()]) it.valueRef() += (tau - applied) * scale * M[it.row()];
      applied = tau;
      ok = solver.factorize(H);
    }
  }
  m_contactRows.clear();
  m_contactRowWeight.clear();
  m_contactRowCrossing.clear();
  if (!ok) return gp;  // no adjoint correction possible; the partial derivative is returned
  m_factorised = true;
  Eigen::VectorXd w = solver.solve(gx);
  for (int i : fixedDofs) w[i] = 0;
  const bool weightedRows = m_contact && m_contactWeight != 0 && m_contactGaussNewton;
  const ContactObjective* rowSource = weightedRows ? m_contact.get() : m_constraintRows.get();
  const double rowWeight = weightedRows ? m_contactWeight : 0.0;
  if (rowSource) {
    // Gauss-Newton rows of the active normal contact terms: a_k = d_p f_n - E_px H^-1 d_x f_n
    const std::vector<ActiveNormalTerm> act = rowSource->activeNormalTerms(model);
    std::vector<int> cs;
    for (const auto& t : act) cs.push_back(t.crossing);
    const std::vector<Eigen::VectorXd> q = normalForcePartials(model, cs);
    const int nx = model.numSimDofs();
    for (size_t k = 0; k < act.size(); ++k) {
      Eigen::VectorXd qx = q[k].head(nx);
      for (int i : fixedDofs) qx[i] = 0;
      Eigen::VectorXd y = solver.solve(qx);
      for (int i : fixedDofs) y[i] = 0;
      Eigen::VectorXd a = q[k].tail(model.numDesignDofs()) - blocks.xp.transpose() * y;
      if (!a.allFinite()) continue;
      m_contactRows.push_back(std::move(a));
      m_contactRowWeight.push_back(rowWeight * act[k].weight);
      m_contactRowCrossing.push_back(act[k].crossing);
    }
  }
  return gp - blocks.xp.transpose() * w;
}

Eigen::VectorXd DesignObjective::predictStateChange(const Eigen::VectorXd& dp) const {
  if (!m_factorised || !m_solver) return {};
  Eigen::VectorXd rhs = -(m_blocks.xp * dp);
  for (int i : m_fixed) rhs[i] = 0;
  Eigen::VectorXd dx = m_solver->solve(rhs);
  for (int i : m_fixed) dx[i] = 0;
  if (!dx.allFinite()) return {};
  return dx;
}

Eigen::VectorXd DesignObjective::targetHessianProduct(const Eigen::VectorXd& dx) const {
  const double bt = m_targetWeight / (m_l0 * m_l0);
  Eigen::VectorXd out = bt * m_crossingDiag.cwiseProduct(dx);
  for (size_t i = 0; i < m_sampleHess.size(); ++i) {
    const int k = m_sampleDof[i];
    out.segment<3>(k) += bt * (m_sampleHess[i] * dx.segment<3>(k));
  }
  return out;
}

Eigen::VectorXd DesignObjective::gaussNewtonProduct(const Eigen::VectorXd& v) const {
  if (!m_factorised || !m_solver) return {};
  const double a = m_elasticWeight / m_E0;
  // linearised state change dx = -H^-1 E_xp v (as the warm-start prediction)
  Eigen::VectorXd rhs = -(m_blocks.xp * v);
  for (int i : m_fixed) rhs[i] = 0;
  Eigen::VectorXd dx = m_solver->solve(rhs);
  for (int i : m_fixed) dx[i] = 0;
  // D^T W dx = -E_px H^-1 (W dx)
  Eigen::VectorXd wdx = targetHessianProduct(dx);
  for (int i : m_fixed) wdx[i] = 0;
  Eigen::VectorXd y = m_solver->solve(wdx);
  for (int i : m_fixed) y[i] = 0;
  Eigen::VectorXd out = m_blocks.pp.selfadjointView<Eigen::Upper>() * v;
  out *= a;
  Eigen::VectorXd ax = a * dx - y;
  out += m_blocks.xp.transpose() * ax;
  Eigen::VectorXd sv = m_smoothHess.selfadjointView<Eigen::Upper>() * v;
  out += m_smoothingWeight * sv;
  for (size_t k = 0; k < m_contactRows.size(); ++k)
    if (m_contactRowWeight[k] != 0) out += (m_contactRowWeight[k] * m_contactRows[k].dot(v)) * m_contactRows[k];
  if (!out.allFinite()) return {};
  return out;
}

namespace {

struct Stage2Context {
  sim::WeaveModel* model = nullptr;
  DesignObjective* objective = nullptr;
  const Stage2Options* options = nullptr;
  const IterationCallback* callback = nullptr;
  const detail::PhaseInspector* inspect = nullptr;
  bool goalReached = false;
  Progress* progress = nullptr;
  std::shared_ptr<const SurfaceQuery> surface;
  std::string stage, phase;
  Clock::time_point t0;
  nlopt_opt opt = nullptr;
  // last successful equilibrium (warm start)
  // x's angles are relative to the model's reference frames, so a state is (frames, x)
  Eigen::VectorXd xGood, pGood, gGood;
  std::vector<double> fGood, fBest;
  double jGood = std::numeric_limits<double>::infinity();
  Eigen::VectorXd pBest, xBest;
  double jBest = std::numeric_limits<double>::infinity();
  int evaluations = 0, failures = 0;
  bool cancelled = false, outOfTime = false;
  // the last evaluation's largest rod-vertex distance between equilibrium and prediction (-1: none)
  double stateDeviation = -1;
};

double stage2Objective(unsigned n, const double* pv, double* grad, void* data) {
  auto& c = *static_cast<Stage2Context*>(data);
  sim::WeaveModel& m = *c.model;
  if (c.progress && c.progress->cancelled()) {
    c.cancelled = true;
    if (c.opt) nlopt_force_stop(c.opt);
  }
  if (c.options->timeBudgetSeconds > 0 && since(c.t0) > c.options->timeBudgetSeconds) {
    c.outOfTime = true;
    if (c.opt) nlopt_force_stop(c.opt);
  }
  Eigen::Map<const Eigen::VectorXd> p(pv, n);
  ++c.evaluations;
  // warm start from the last good equilibrium
  auto restoreGood = [&]() {
    m.setDesign(c.pGood);
    m.setSourceFrames(c.fGood);
    m.setDoFs(c.xGood);
  };
  restoreGood();
  m.setDesign(p);
  std::vector<Eigen::Vector3d> predicted;  // rod vertices at the first-order prediction
  {
    // first-order prediction of the new equilibrium, kept only if it lowers the energy
    Eigen::VectorXd dx = c.objective->predictStateChange(p - c.pGood);
    if (dx.size() == c.xGood.size()) {
      const double e0 = m.energy();
      m.setDoFs(c.xGood + dx);
      predicted = allRodPoints(m);
      const double e1 = m.energy();
      if (!(std::isfinite(e1) && e1 < e0)) m.setDoFs(c.xGood);
    }
  }
  sim::EquilibriumOptions eo;
  eo.maxIterations = c.options->equilibriumIterations;
  eo.gradientTolerance = c.options->equilibriumTolerance;
  eo.fixedVariables = c.options->fixedDofs;
  sim::EquilibriumResult er = sim::solveEquilibrium(m, eo);
  c.stateDeviation = -1;
  if (!predicted.empty()) {
    const std::vector<Eigen::Vector3d> reached = allRodPoints(m);
    c.stateDeviation = 0;
    for (size_t i = 0; i < reached.size(); ++i)
      c.stateDeviation = std::max(c.stateDeviation, (reached[i] - predicted[i]).norm());
  }
  if (!er.converged || !m.getDoFs().allFinite()) {
    ++c.failures;
    restoreGood();
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = c.gGood;
    return c.jGood * 10 + 1e10;  // a failed equilibrium rejects the step, never poisons the run
  }
  DesignObjectiveParts parts;
  Eigen::VectorXd g = c.objective->adjointGradient(m, &parts, c.options->fixedDofs);
  double J = parts.total();
  if (!std::isfinite(J) || !g.allFinite()) {
    ++c.failures;
    restoreGood();
    if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = c.gGood;
    return c.jGood * 10 + 1e10;
  }
  c.xGood = m.getDoFs();
  c.fGood = m.sourceFrames();
  c.pGood = p;
  c.gGood = g;
  c.jGood = J;
  if (J < c.jBest) { c.jBest = J; c.pBest = p; c.xBest = c.xGood; c.fBest = c.fGood; }
  if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = g;
  IterationRecord r;
  r.stage = c.stage; r.phase = c.phase; r.iteration = c.evaluations; r.seconds = since(c.t0);
  r.objective = J; r.elastic = parts.elastic; r.target = parts.target; r.regularization = parts.restLength;
  r.smoothing = parts.smoothing; r.contact = parts.contact; r.gradientNorm = g.norm();
  r.stateDeviation = c.stateDeviation;
  if (c.inspect && *c.inspect && (*c.inspect)(m, r)) {
    // the stage's goal is reached at this design: keep it (even if an earlier one had a lower J)
    c.goalReached = true;
    c.jBest = J; c.pBest = p; c.xBest = c.xGood; c.fBest = c.fGood;
    if (c.opt) nlopt_force_stop(c.opt);
  }
  if (c.callback && *c.callback) (*c.callback)(r);
  if (c.progress)
    c.progress->report("stage " + c.stage, -1, "phase " + c.phase + " evaluation " + std::to_string(c.evaluations));
  return J;
}

// A phase's evaluation context, starting from the model's current design and equilibrium.
void initContext(Stage2Context& c, sim::WeaveModel& model, DesignObjective& objective, const Stage2Options& o,
                 const std::string& stage, const std::string& phase, Clock::time_point t0,
                 const IterationCallback& callback, Progress* progress, const detail::PhaseInspector& inspect) {
  c.inspect = &inspect;
  c.model = &model;
  c.objective = &objective;
  c.options = &o;
  c.callback = &callback;
  c.progress = progress;
  c.stage = stage;
  c.phase = phase;
  c.t0 = t0;
  c.xGood = model.getDoFs();
  c.fGood = model.sourceFrames();
  c.pGood = model.getDesign();
  c.jBest = c.jGood = std::numeric_limits<double>::infinity();
  c.gGood = Eigen::VectorXd::Zero(model.numDesignDofs());
}

// bounds: |kappa| <= 2 pi (0 for straight strips), L >= 0.125 min L (recomputed per phase);
// clamps p into them
void designBounds(const sim::WeaveModel& model, Eigen::VectorXd& p, std::vector<double>& lb, std::vector<double>& ub,
                  bool straight) {
  const int np = model.numDesignDofs();
  lb.assign(np, straight ? 0.0 : -2 * M_PI);
  ub.assign(np, straight ? 0.0 : 2 * M_PI);
  double minL = std::numeric_limits<double>::infinity();
  for (int s = 0; s < model.numSegments(); ++s) minL = std::min(minL, p[model.restLengthIndex(s)]);
  for (int s = 0; s < model.numSegments(); ++s) {
    lb[model.restLengthIndex(s)] = 0.125 * minL;
    ub[model.restLengthIndex(s)] = HUGE_VAL;
  }
  for (int i = 0; i < np; ++i) p[i] = std::min(std::max(p[i], lb[i]), ub[i]);
}

}  // namespace

std::string detail::PhaseResult::describe() const {
  const std::string how = goalReached    ? "goal reached"
                          : iterationLimit ? "iteration limit"
                          : success      ? "converged"
                          : outOfTime    ? "time budget reached"
                                         : "stopped (nlopt " + std::to_string(nloptResult) + ")";
  if (optimizer == "gauss-newton")
    return how + " (gauss-newton), " + std::to_string(evaluations) + " evaluations, " + std::to_string(hessianProducts) +
           " Hessian products, " + std::to_string(rejectedSteps) + " steps rejected (" + std::to_string(failures) +
           " failed equilibria, " + std::to_string(unstableRejected) + " unstable" +
           (infeasibleRejected ? ", " + std::to_string(infeasibleRejected) + " infeasible" : "") +
           (branchRejected ? ", " + std::to_string(branchRejected) + " off the predicted branch" : "") + ")";
  return how + ", " + std::to_string(evaluations) + " evaluations, " + std::to_string(failures) +
         " rejected (equilibrium failed), " + std::to_string(restarts) + " restarts";
}

detail::PhaseResult detail::optimiseDesignPhase(sim::WeaveModel& model, DesignObjective& objective,
                                                const Stage2Options& o, int maxEvaluations, const std::string& stage,
                                                const std::string& phase, Clock::time_point t0,
                                                const IterationCallback& callback, Progress* progress,
                                                const PhaseInspector& inspect) {
  if (o.optimizer == DesignOptimizer::GaussNewton)
    return optimiseDesignPhaseGaussNewton(model, objective, o, maxEvaluations, stage, phase, t0, callback, progress,
                                          inspect);
  Stage2Context c;
  initContext(c, model, objective, o, stage, phase, t0, callback, progress, inspect);
  const int np = model.numDesignDofs();
  Eigen::VectorXd p = model.getDesign();
  std::vector<double> lb, ub;
  designBounds(model, p, lb, ub, o.straight);
  // L-BFGS with bounds; when it gives up (a run of failed equilibria corrupts its line search),
  // restart it from the best design so far with a fresh memory, a few times per phase.
  nlopt_result r = NLOPT_FAILURE;
  c.evaluations = 0;
  int restarts = 0;
  for (;;) {
    nlopt_opt opt = nlopt_create(NLOPT_LD_LBFGS, (unsigned)np);
    c.opt = opt;
    nlopt_set_lower_bounds(opt, lb.data());
    nlopt_set_upper_bounds(opt, ub.data());
    nlopt_set_min_objective(opt, stage2Objective, &c);
    nlopt_set_maxeval(opt, std::max(1, maxEvaluations - c.evaluations));
    nlopt_set_ftol_rel(opt, o.relativeTolerance);
    nlopt_set_vector_storage(opt, 10);
    double fmin = 0;
    r = nlopt_optimize(opt, p.data(), &fmin);
    nlopt_destroy(opt);
    c.opt = nullptr;
    const bool failed = r < 0 && r != NLOPT_FORCED_STOP;
    if (!failed || c.cancelled || c.outOfTime || restarts >= 3 || c.evaluations >= maxEvaluations ||
        !std::isfinite(c.jBest))
      break;
    ++restarts;
    p = c.pBest;
    c.pGood = c.pBest;
    c.xGood = c.xBest;
    c.fGood = c.fBest;
    c.jGood = c.jBest;
  }
  if (std::isfinite(c.jBest)) {
    model.setDesign(c.pBest);
    model.setSourceFrames(c.fBest);
    model.setDoFs(c.xBest);
  }
  PhaseResult pr;
  pr.nloptResult = (int)r;
  pr.evaluations = c.evaluations;
  pr.failures = c.failures;
  pr.restarts = restarts;
  pr.cancelled = c.cancelled;
  pr.outOfTime = c.outOfTime;
  pr.success = r == NLOPT_SUCCESS || r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED;
  pr.iterationLimit = r == NLOPT_MAXEVAL_REACHED;
  pr.foundGood = std::isfinite(c.jBest);
  pr.goalReached = c.goalReached;
  return pr;
}

// Trust-region Newton-CG (Steihaug-Toint) on the Gauss-Newton Hessian of J, in scaled variables
// u = p / d (d = 1 for curvatures, the mean rest length for lengths). Variables at a bound whose
// gradient pushes outwards are frozen for the step; the step is clamped into the bounds and its
// model decrease recomputed. A failed equilibrium is a rejected step (the radius shrinks), so a
// run of failures cannot derail the search as it can L-BFGS's line search. So is a trial whose
// equilibrium ends farther than maxStateDeviation ribbon widths from its first-order prediction:
// the state jumped to another branch (measured on ducko_v2_1 at resolution 20: the beak-tip
// crossing 227 snapping from 19 to 70 degrees off the surface normal in one phase-2 step), where
// the model built on the linearised state does not hold and J(p) depends on the path taken.
detail::PhaseResult detail::optimiseDesignPhaseGaussNewton(sim::WeaveModel& model, DesignObjective& objective,
                                                           const Stage2Options& o, int maxEvaluations,
                                                           const std::string& stage, const std::string& phase,
                                                           Clock::time_point t0, const IterationCallback& callback,
                                                           Progress* progress, const PhaseInspector& inspect,
                                                           const Feasibility& feasible) {
  // Each rejected step shrinks the radius 4x, so evaluations must not fail for want of Newton
  // iterations: on small_pseudo_sphere_1's last phase (attraction 1e-5, soft open boundary) 34 of
  // 78 evaluations hit a 50-iteration limit at |g| ~1e-6 and the radius collapsed to 1e-9; with
  // 200 none failed and the phase converged in 41 evaluations.
  Stage2Options og = o;
  og.equilibriumIterations = std::max(o.equilibriumIterations, 200);
  Stage2Context c;
  initContext(c, model, objective, og, stage, phase, t0, callback, progress, inspect);
  const int np = model.numDesignDofs();
  Eigen::VectorXd p = model.getDesign();
  std::vector<double> lb, ub;
  designBounds(model, p, lb, ub, o.straight);
  c.evaluations = 0;
  PhaseResult pr;
  pr.optimizer = "gauss-newton";
  Eigen::VectorXd d = Eigen::VectorXd::Ones(np);
  {
    double meanL = 0;
    for (int s = 0; s < model.numSegments(); ++s) meanL += p[model.restLengthIndex(s)];
    meanL /= std::max(1, model.numSegments());
    if (meanL > 0)
      for (int s = 0; s < model.numSegments(); ++s) d[model.restLengthIndex(s)] = meanL;
  }
  // the branch test's distance: maxStateDeviation ribbon widths (the widest edge)
  double widest = 0;
  for (int s = 0; s < model.numSegments(); ++s)
    for (double w : model.edgeWidths(s)) widest = std::max(widest, w);
  const double branchLimit = o.maxStateDeviation > 0 ? o.maxStateDeviation * widest : 0.0;
  Eigen::VectorXd g(np), gTrial(np);
  double J = stage2Objective((unsigned)np, p.data(), g.data(), &c);
  bool haveState = c.failures == 0 && std::isfinite(J);
  bool stable = !objective.lastHessianIndefinite();
  double radius = o.initialRadius > 0 ? o.initialRadius : 0.1 * std::sqrt((double)np), g0 = -1;
  int stalls = 0;
  // projectContactRows: an orthonormal basis Q of the scaled, free contact rows d * a_k at the
  // current iterate; the CG works with P = I - Q Q^T (gradient and products projected)
  Eigen::MatrixXd Q;
  auto project = [&](Eigen::VectorXd v) {
    if (Q.cols() > 0) v -= Q * (Q.transpose() * v);
    return v;
  };
  auto hessU = [&](const Eigen::VectorXd& v0, const std::vector<char>& freeVar) {
    const Eigen::VectorXd v = project(v0);
    Eigen::VectorXd pv = d.cwiseProduct(v);
    Eigen::VectorXd hv = objective.gaussNewtonProduct(pv);
    ++pr.hessianProducts;
    if (hv.size() != np) return hv;
    hv = d.cwiseProduct(hv);
    for (int i = 0; i < np; ++i)
      if (!freeVar[i]) hv[i] = 0;
    return project(hv);
  };
  while (haveState && c.evaluations < maxEvaluations && !c.cancelled && !c.outOfTime && !c.goalReached) {
    std::vector<char> freeVar(np, 1);
    for (int i = 0; i < np; ++i)
      if ((p[i] <= lb[i] && g[i] > 0) || (p[i] >= ub[i] && g[i] < 0)) freeVar[i] = 0;
    Eigen::VectorXd gu = d.cwiseProduct(g);
    for (int i = 0; i < np; ++i)
      if (!freeVar[i]) gu[i] = 0;
    Q.resize(np, 0);
    if (o.projectContactRows && !objective.contactJacobianRows().empty()) {
      const auto& rows = objective.contactJacobianRows();
      Eigen::MatrixXd At(np, (Eigen::Index)rows.size());
      for (size_t k = 0; k < rows.size(); ++k) {
        At.col((Eigen::Index)k) = d.cwiseProduct(rows[k]);
        for (int i = 0; i < np; ++i)
          if (!freeVar[i]) At((Eigen::Index)i, (Eigen::Index)k) = 0;
      }
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(At);
      qr.setThreshold(1e-10);
      const Eigen::Index rank = qr.rank();
      Q = qr.householderQ() * Eigen::MatrixXd::Identity(np, rank);
      gu = project(gu);
    }
    const double gn = gu.norm();
    Eigen::VectorXd guFull = d.cwiseProduct(g);  // the model's linear term (unprojected)
    for (int i = 0; i < np; ++i)
      if (!freeVar[i]) guFull[i] = 0;
    if (g0 < 0) g0 = gn;
    if (!(gn > o.phaseGradientReduction * std::max(g0, 1e-300))) { pr.success = true; break; }
    // Steihaug CG on min g.s + 1/2 s.H.s, |s| <= radius, with Eisenstat-Walker forcing
    Eigen::VectorXd s = Eigen::VectorXd::Zero(np), r = -gu, dir = r;
    double rr = r.squaredNorm();
    // CG to 1% of the gradient: the products cost two triangular solves each, far less than the
    // equilibrium each step needs (Eisenstat-Walker forcing up to 0.5 gave linear convergence)
    const double cgTol = 1e-2 * gn;
    bool noProduct = false;
    auto toBoundary = [&](const Eigen::VectorXd& sv, const Eigen::VectorXd& dv) {
      const double a = dv.squaredNorm(), b = 2 * sv.dot(dv), cc = sv.squaredNorm() - radius * radius;
      const double tau = (-b + std::sqrt(std::max(0.0, b * b - 4 * a * cc))) / (2 * a);
      return Eigen::VectorXd(sv + tau * dv);
    };
    for (int k = 0; k < 200; ++k) {
      Eigen::VectorXd hd = hessU(dir, freeVar);
      if (hd.size() != np) { noProduct = true; break; }
      const double dhd = dir.dot(hd);
      if (!(dhd > 0)) { s = toBoundary(s, dir); break; }
      const double alpha = rr / dhd;
      if ((s + alpha * dir).norm() >= radius) { s = toBoundary(s, dir); break; }
      s += alpha * dir;
      r -= alpha * hd;
      const double rrNew = r.squaredNorm();
      if (std::sqrt(rrNew) <= cgTol) break;
      dir = r + (rrNew / rr) * dir;
      rr = rrNew;
    }
    if (noProduct || !s.allFinite() || s.squaredNorm() == 0) {
      // no factorisation (or no step): a scaled steepest-descent step to the radius
      s = -gu * (radius / std::max(gn, 1e-300));
    }
    Eigen::VectorXd pTrial = p + d.cwiseProduct(s);
    for (int i = 0; i < np; ++i) pTrial[i] = std::min(std::max(pTrial[i], lb[i]), ub[i]);
    Eigen::VectorXd su = (pTrial - p).cwiseQuotient(d);
    Eigen::VectorXd hsu = hessU(su, std::vector<char>(np, 1));
    double predicted = -guFull.dot(su);
    if (hsu.size() == np) predicted -= 0.5 * su.dot(hsu);
    // the model promises less than the equilibria's precision: converged
    if (predicted > 0 && predicted < 1e-9 * std::abs(J)) { pr.success = true; break; }
    if (!(predicted > 0)) {
      radius *= 0.25;
      ++pr.rejectedSteps;
      if (radius < 1e-10) break;
      continue;
    }
    // remember the accepted iterate (the evaluation moves the context's state to the trial)
    const Eigen::VectorXd xSave = c.xGood, pSave = c.pGood, gSave = c.gGood;
    const std::vector<double> fSave = c.fGood;
    const double jSave = c.jGood;
    const int failuresBefore = c.failures;
    const double jTrial = stage2Objective((unsigned)np, pTrial.data(), gTrial.data(), &c);
    // the inspector's goal (stage III: nothing separates) counts only on a step that lowers J
    if (c.goalReached && !(jTrial < J)) c.goalReached = false;
    if (c.goalReached) break;
    bool failed = c.failures > failuresBefore;
    // do not step from a stable equilibrium onto an unstable one (a saddle of the energy): the
    // design would sit on a branch that snaps (J is discontinuous there)
    if (!failed && stable && objective.lastHessianIndefinite()) {
      failed = true;
      ++pr.unstableRejected;
    }
    if (!failed && feasible && !feasible(model)) {
      failed = true;
      ++pr.infeasibleRejected;
    }
    // the equilibrium snapped to another branch: outside the model's validity, whatever J did
    if (!failed && branchLimit > 0 && c.stateDeviation > branchLimit) {
      failed = true;
      ++pr.branchRejected;
    }
    const double rho = failed ? -1.0 : (J - jTrial) / predicted;
    const double stepNorm = su.norm();
    if (rho < 0.25) radius = 0.25 * stepNorm;
    else if (rho > 0.75 && stepNorm > 0.99 * radius) radius = 2 * radius;
    if (!failed && rho > 1e-4) {
      const double decrease = J - jTrial;
      stable = !objective.lastHessianIndefinite();
      p = pTrial;
      g = gTrial;
      stalls = decrease < o.relativeTolerance * std::abs(J) ? stalls + 1 : 0;
      J = jTrial;
      if (stalls >= 3) { pr.success = true; break; }
      continue;
    }
    ++pr.rejectedSteps;
    if (c.failures == failuresBefore) {
      // back to the accepted iterate, and its factorisation for the next Hessian products
      model.setDesign(pSave);
      model.setSourceFrames(fSave);
      model.setDoFs(xSave);
      objective.adjointGradient(model, nullptr, o.fixedDofs);
      c.xGood = model.getDoFs();
      c.fGood = model.sourceFrames();
      c.pGood = pSave;
      c.gGood = gSave;
      c.jGood = jSave;
    }
    if (radius < 1e-10) break;
  }
  // the accepted iterate (every accepted step lowered J; trial points may have been unstable)
  if (haveState) {
    model.setDesign(c.pGood);
    model.setSourceFrames(c.fGood);
    model.setDoFs(c.xGood);
  }
  pr.finalRadius = radius;
  pr.evaluations = c.evaluations;
  pr.failures = c.failures;
  pr.cancelled = c.cancelled;
  pr.outOfTime = c.outOfTime;
  pr.iterationLimit = !pr.success && c.evaluations >= maxEvaluations;
  pr.foundGood = std::isfinite(c.jBest);
  pr.goalReached = c.goalReached;
  return pr;
}

void detail::levelTargetWeight(DesignObjective& objective, const sim::WeaveModel& model, const SurfaceQuery& surface) {
  DesignObjectiveParts v = objective.evaluate(model, nullptr, nullptr);
  std::vector<Eigen::Vector3d> pts = allRodPoints(model);
  double maxDist = 0;
  for (auto& q : surface.closest(pts)) maxDist = std::max(maxDist, std::sqrt(q.squaredDistance));
  const double l0 = bboxDiagonal(pts);
  if (v.target > 0 && v.elastic > v.target && maxDist > 0.03 * l0) {
    objective.targetWeight() *= v.elastic / v.target;
    v.target = v.elastic;
  }
  if (v.target > 0 && v.restLength + v.smoothing > v.target) objective.targetWeight() *= (v.restLength + v.smoothing) / v.target;
}

StageResult runStage2(sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                      const std::vector<Eigen::Vector3d>& targets, const Stage2Options& o,
                      const IterationCallback& callback, Progress* progress) {
  StageResult res;
  const Clock::time_point t0 = Clock::now();
  DesignObjective objective(model, surface, targets, o);
  sim::EquilibriumOptions eo;
  eo.gradientTolerance = o.equilibriumTolerance;
  eo.maxIterations = 200;
  eo.fixedVariables = o.fixedDofs;
  bool allConverged = true;
  int totalIterations = 0, branchRejected = 0;
  // the fit at the start (at the final attraction weight: the state stage I or a checkpoint left)
  auto fitOf = [&](const sim::WeaveModel& m) {
    if (o.simFit) return o.simFit(m);
    const std::vector<double> e = sampleCornerDistances(m, *surface, objective);
    return e.empty() ? 0.0 : *std::max_element(e.begin(), e.end()) / bboxDiagonal(allRodPoints(m));
  };
  if (o.resume.phasesDone == 0 && surface) res.fitBefore = fitOf(model);
  double earlierSeconds = 0;
  if (o.resume.phasesDone > 0) {
    if (o.resume.phasesDone >= (int)o.attractionSchedule.size())
      throw std::invalid_argument("stage II resume: more phases done than scheduled");
    objective.restoreNormalisation(o.resume.e0, o.resume.l0, o.resume.rl0);
    objective.targetWeight() = o.resume.targetWeight;
    totalIterations = o.resume.evaluations;
    earlierSeconds = o.resume.seconds;
    allConverged = o.resume.converged;
  }
  for (size_t phase = (size_t)std::max(0, o.resume.phasesDone); phase < o.attractionSchedule.size(); ++phase) {
    const std::string phaseName = std::to_string(phase + 1);
    model.setAttractionWeight(o.attractionSchedule[phase]);
    sim::EquilibriumResult er = sim::solveEquilibrium(model, eo);
    if (!er.converged) { res.status = "equilibrium failed at the start of phase " + phaseName; allConverged = false; }
    if (o.levelWeights) detail::levelTargetWeight(objective, model, *surface);
    Stage2Options op = o;
    if (phase + 1 < o.attractionSchedule.size()) op.phaseGradientReduction = o.intermediatePhaseGradientReduction;
    detail::PhaseResult pr = detail::optimiseDesignPhase(model, objective, op, o.maxIterationsPerPhase, "2", phaseName,
                                                         t0, callback, progress);
    totalIterations += pr.evaluations;
    if (pr.cancelled) throw Cancelled();
    if (pr.outOfTime) { res.status = "time budget reached in phase " + phaseName; allConverged = false; break; }
    if (!pr.success) allConverged = false;
    branchRejected += pr.branchRejected;
    res.status = "phase " + phaseName + ": " + pr.describe();
    if (o.onPhaseEnd && phase + 1 < o.attractionSchedule.size()) {
      Stage2Progress pg;
      pg.phasesDone = (int)phase + 1;
      pg.e0 = objective.e0();
      pg.l0 = objective.l0();
      pg.rl0 = objective.rl0();
      pg.targetWeight = objective.targetWeight();
      pg.evaluations = totalIterations;
      pg.seconds = earlierSeconds + since(t0);
      pg.converged = allConverged;
      o.onPhaseEnd(pg);
    }
  }
  // final equilibrium at the last attraction weight, solved tightly so that the saved state is an
  // equilibrium to the precision a reload re-checks
  eo.gradientTolerance = std::min(eo.gradientTolerance, 1e-9);
  sim::EquilibriumResult er = sim::solveEquilibrium(model, eo);
  if (!er.converged && er.gradientNorm < 1e-7) er.converged = true;  // stalled at the energy's precision
  if (!er.converged) allConverged = false;
  res.converged = allConverged;
  res.iterations = totalIterations;
  if (branchRejected > 0)
    res.status += "; stage II: " + std::to_string(branchRejected) + " trials off the predicted branch rejected";
  res.objective = objective.evaluate(model, nullptr, nullptr).total();
  if (res.fitBefore >= 0) {
    res.fitAfter = fitOf(model);
    res.fitWorse = res.fitAfter > res.fitBefore;
    if (res.fitWorse)
      res.status += "; fit worse than at the start of stage II (" + std::to_string(res.fitBefore) + " -> " +
                    std::to_string(res.fitAfter) + ", J " + std::to_string(res.objective) + ")";
  }
  res.seconds = earlierSeconds + since(t0);
  return res;
}

}  // namespace weft::inverse
