// Stage III: contact-force optimisation at equilibrium (Ren, Panetta et al. 2021 §5.3;
// reference-notes.md §8.2-§8.3, the authors' contact_optimization / level_contact_weight).
// After stage II (and flipping) the separation forces of the interior crossings are computed; if
// none separates (f_n > 0), the stage is skipped ("only where separation is detected", as the
// paper says; the authors' driver runs it unconditionally). Otherwise, at attraction weight 1e-5:
//  * Constrained (default): a fresh stage-II objective J (new E0, l0, rl0, target weight levelled
//    as in stage II) is minimised subject to f_n,k <= -margin at every interior crossing k, by an
//    augmented Lagrangian whose subproblems run on the Gauss-Newton trust region (design_phase.hpp)
//    with the active constraint terms in the Gauss-Newton model (their Jacobian rows through the
//    adjoint state sensitivity). The lowest-J design evaluated with no interior crossing
//    separating (all f_n < -margin / 10, a stable equilibrium) is kept.
//  * Penalty (the authors'): a fresh stage-II objective (target weight 5e5 unlevelled) plus w_c C
//    is minimised with the stage-II adjoint on L-BFGS or the trust region, after levelling:
//      if E > C or T > C: the E and T weights are multiplied by C / max(E, T);
//      if R + S > C:      w_c is multiplied by (R + S) / C   (weighted term values);
//    by default it stops at the first evaluated design without separating crossings.
// eps = the 75th percentile of the separation forces (boundary crossings as 0) clamped to <= 0.
// Then (both) a polish: the stage-II objective on the trust region, refusing every trial after
// which an interior crossing's f_n is above -1e-3 |eps|.
// Units: forces in E x length^2; objectives dimensionless.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "design_phase.hpp"
#include "weft/inverse/contact.hpp"
#include "weft/inverse/stages.hpp"

namespace weft::inverse {
namespace {
std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

struct Snapshot {
  Eigen::VectorXd p, x;
  std::vector<double> frames;
  double j = std::numeric_limits<double>::infinity();
  bool valid() const { return std::isfinite(j); }
  void take(const sim::WeaveModel& m, double jv) {
    p = m.getDesign();
    x = m.getDoFs();
    frames = m.sourceFrames();
    j = jv;
  }
  void restore(sim::WeaveModel& m) const {
    m.setDesign(p);
    m.setSourceFrames(frames);
    m.setDoFs(x);
  }
};

// largest interior f_n (-inf if there is no interior crossing)
double maxInteriorForce(const sim::WeaveModel& m, const SeparationSummary& s) {
  double v = -std::numeric_limits<double>::infinity();
  for (size_t c = 0; c < s.normalForce.size(); ++c)
    if (m.network().crossings()[c].valence == 4) v = std::max(v, s.normalForce[c]);
  return v;
}

struct MethodOutcome {
  bool converged = false, foundGood = false, goalReached = false;
  bool stalled = false;
  std::vector<int> unclosable;
  std::vector<double> unclosableViolation;
  int evaluations = 0;
  std::string status;
};

// The augmented Lagrangian of Stage3Method::Constrained (see the file comment).
MethodOutcome runConstrained(sim::WeaveModel& model, DesignObjective& fit, const Stage3Options& o, double margin,
                             std::chrono::steady_clock::time_point t0, const IterationCallback& callback,
                             Progress* progress, double& muOut) {
  MethodOutcome out;
  const int J = model.numCrossings();
  const auto& crs = model.network().crossings();
  std::vector<double> lambda(J, 0.0);
  const double j0 = fit.evaluate(model, nullptr, nullptr).total();
  SeparationSummary s0 = separationForces(model);
  double viol = 0, maxViol = 0;
  for (int c = 0; c < J; ++c)
    if (crs[c].valence == 4) {
      const double v = std::max(0.0, s0.normalForce[c] + margin);
      viol += v * v;
      maxViol = std::max(maxViol, v);
    }
  // mu such that the first penalty (mu/2) sum c_+^2 equals J: the constraints matter from the start
  double mu = j0 > 0 && viol > 0 ? o.initialPenaltyRatio * 2 * j0 / viol : 1.0;
  Snapshot best;
  const double feasibleBelow = -0.1 * margin;
  detail::PhaseInspector inspect = [&](const sim::WeaveModel& m, IterationRecord& r) {
    const SeparationSummary s = separationForces(m);
    r.separating = s.separating;
    r.maxSeparation = s.max;
    const double jfit = r.objective - r.contact;
    if (maxInteriorForce(m, s) < feasibleBelow && !fit.lastHessianIndefinite() && jfit < best.j) best.take(m, jfit);
    return false;
  };
  double radius = o.initialRadius;
  int left = o.maxIterations;
  std::string log;
  int outer = 0, subproblems = 0;
  double lastBest = std::numeric_limits<double>::infinity();
  // infeasibility: the largest violation over the last subproblems (stallSubproblems)
  std::vector<double> violations{maxViol};
  for (; outer < o.outerIterations && left > 0; ++outer) {
    ContactWeights cw;
    cw.normal = 1;
    cw.tangential = 0;
    cw.torque = 0;
    cw.boundaryNormal = cw.boundaryTangential = cw.boundaryTorque = 0;
    cw.thresholds.assign(J, 0.0);
    for (int c = 0; c < J; ++c) cw.thresholds[c] = -(margin + lambda[c] / mu);
    fit.setContact(std::make_shared<ContactObjective>(model, cw), mu);
    Stage2Options po = o.design;
    po.optimizer = DesignOptimizer::GaussNewton;
    po.relativeTolerance = o.innerTolerance;
    po.initialRadius = radius;
    detail::PhaseResult pr = detail::optimiseDesignPhaseGaussNewton(
        model, fit, po, std::min(o.innerEvaluations, left), "3", "al" + std::to_string(outer + 1), t0, callback,
        progress, inspect);
    if (pr.cancelled) throw Cancelled();
    ++subproblems;
    out.evaluations += pr.evaluations;
    left -= pr.evaluations;
    out.foundGood = out.foundGood || pr.foundGood;
    if (pr.finalRadius > 1e-8) radius = pr.finalRadius;
    if (pr.outOfTime) { log += "; time budget reached"; break; }
    // multipliers at the subproblem's result
    const SeparationSummary s = separationForces(model);
    double newMax = 0;
    int active = 0;
    for (int c = 0; c < J; ++c) {
      if (crs[c].valence != 4) continue;
      const double cv = s.normalForce[c] + margin;
      newMax = std::max(newMax, cv);
      lambda[c] = std::max(0.0, lambda[c] + mu * cv);
      active += lambda[c] > 0;
    }
    log += "; " + std::to_string(outer + 1) + ": mu " + fmt(mu) + ", " + std::to_string(pr.evaluations) +
           " evaluations, max violation " + fmt(newMax) + ", " + std::to_string(active) + " multipliers > 0";
    const bool feasibleNow = newMax <= 0.9 * margin;  // f_n <= -margin / 10
    if (feasibleNow && pr.success) { out.converged = true; break; }
    // a feasible design whose J no longer improves: done
    if (feasibleNow && best.valid() && best.j > lastBest * (1 - 10 * o.innerTolerance)) { out.converged = true; break; }
    lastBest = best.j;
    violations.push_back(std::max(newMax, 0.0));
    const int k = o.stallSubproblems;
    if (k > 0 && newMax > 0.9 * margin && (int)violations.size() > k &&
        violations.back() > (1 - o.stallReduction) * violations[violations.size() - 1 - k]) {
      // no 10% reduction over k subproblems while mu rose 10^k: what stays violated is not closable
      out.stalled = true;
      for (int c = 0; c < J; ++c)
        if (crs[c].valence == 4 && s.normalForce[c] + margin > 0.9 * margin) {
          out.unclosable.push_back(c);
          out.unclosableViolation.push_back(s.normalForce[c] + margin);
        }
      log += "; stalled: max violation " + fmt(violations[violations.size() - 1 - k]) + " -> " + fmt(newMax) +
             " over " + std::to_string(k) + " subproblems, " + std::to_string(out.unclosable.size()) +
             " crossings not closable";
      break;
    }
    if (newMax > 0 && newMax > 0.25 * maxViol) mu *= 10;
    maxViol = std::max(newMax, 0.0);
  }
  muOut = mu;
  fit.setContact(nullptr, 0);
  if (best.valid()) {
    best.restore(model);
    out.goalReached = true;
  }
  out.status = std::string(out.converged ? "converged" : out.stalled ? "stalled" : "stopped") + " (augmented Lagrangian, " +
               std::to_string(subproblems) + " subproblems, " +
               std::to_string(out.evaluations) + " evaluations, margin " + fmt(margin) + ")" +
               (best.valid() ? "; feasible J " + fmt(j0) + " -> " + fmt(best.j) : "; no feasible design found") + log;
  return out;
}

}  // namespace

Stage3Result runStage3(sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                       const std::vector<Eigen::Vector3d>& targets, const Stage3Options& o,
                       const IterationCallback& callback, Progress* progress) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  auto since = [&]() { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  Stage3Result res;
  sim::EquilibriumOptions eo;
  eo.gradientTolerance = o.design.equilibriumTolerance;
  eo.maxIterations = 200;
  eo.fixedVariables = o.design.fixedDofs;
  model.setAttractionWeight(o.attractionWeight);
  sim::EquilibriumResult er0 = sim::solveEquilibrium(model, eo);
  res.before = separationForces(model);
  res.after = res.before;
  if (res.before.separating == 0) {
    res.skipped = true;
    res.stage.converged = true;
    res.stage.status = "skipped: no separating crossings";
    res.stage.seconds = since();
    return res;
  }
  if (progress && progress->cancelled()) throw Cancelled();
  res.threshold = o.automaticThreshold ? contactThreshold(res.before.normalForce) : o.contact.threshold;
  // the stage-II objective, fresh and levelled as in stage II: what the constrained method
  // minimises and what the polish and the report measure
  DesignObjective fit(model, surface, targets, o.design);
  if (o.levelWeights) detail::levelTargetWeight(fit, model, *surface);
  res.fitObjectiveBefore = fit.evaluate(model, nullptr, nullptr).total();

  MethodOutcome mo;
  std::string levelled;
  std::unique_ptr<DesignObjective> penaltyObjective;
  if (o.method == Stage3Method::Constrained) {
    double scale = std::abs(res.threshold);
    if (!(scale > 0)) {
      std::vector<double> a;
      for (size_t c = 0; c < res.before.normalForce.size(); ++c)
        if (model.network().crossings()[c].valence == 4) a.push_back(std::abs(res.before.normalForce[c]));
      if (!a.empty()) {
        std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
        scale = a[a.size() / 2];
      }
    }
    res.margin = o.marginFraction * scale;
    mo = runConstrained(model, fit, o, res.margin, t0, callback, progress, res.contactWeight);
    res.stalled = mo.stalled;
    res.unclosable = mo.unclosable;
    res.unclosableViolation = mo.unclosableViolation;
  } else {
    ContactWeights cw = o.contact;
    cw.threshold = res.threshold;
    penaltyObjective = std::make_unique<DesignObjective>(model, surface, targets, o.design);
    DesignObjective& objective = *penaltyObjective;
    objective.setContact(std::make_shared<ContactObjective>(model, cw), o.contactWeight);
    if (o.levelWeights) {
      DesignObjectiveParts v = objective.evaluate(model, nullptr, nullptr);
      if (v.contact > 0) {
        if (v.elastic > v.contact || v.target > v.contact) {
          const double f = v.contact / std::max(v.elastic, v.target);
          objective.elasticWeight() *= f;
          objective.targetWeight() *= f;
          levelled += "E, T weights x " + fmt(f);
        }
        if (v.restLength + v.smoothing > v.contact) {
          const double f = (v.restLength + v.smoothing) / v.contact;
          objective.contactWeight() *= f;
          levelled += std::string(levelled.empty() ? "" : ", ") + "contact weight x " + fmt(f);
        }
      }
    }
    res.contactWeight = objective.contactWeight();
    detail::PhaseInspector inspect = [&](const sim::WeaveModel& m, IterationRecord& r) {
      const SeparationSummary s = separationForces(m);
      r.separating = s.separating;
      r.maxSeparation = s.max;
      return o.stopWhenSeparated && s.separating == 0;
    };
    Stage2Options phaseOptions = o.design;
    phaseOptions.optimizer = o.optimizer;
    detail::PhaseResult pr = detail::optimiseDesignPhase(model, objective, phaseOptions, o.maxIterations, "3", "1",
                                                         t0, callback, progress, inspect);
    if (pr.cancelled) throw Cancelled();
    mo.converged = pr.success || pr.goalReached;
    mo.foundGood = pr.foundGood;
    mo.goalReached = pr.goalReached;
    mo.evaluations = pr.evaluations;
    mo.status = pr.describe() + (levelled.empty() ? "" : "; levelled: " + levelled);
  }

  std::string polished;
  if (mo.goalReached && o.polishEvaluations > 0) {
    // recover fit: the stage-II objective (no contact term) on the trust region, refusing any step
    // after which a crossing separates or comes within a margin of it (1e-3 |eps|, so that the
    // final tight equilibrium cannot tip a crossing at f_n ~ 0 over)
    DesignObjective pf(model, surface, targets, o.design);
    if (o.levelWeights) detail::levelTargetWeight(pf, model, *surface);
    Stage2Options po = o.design;
    po.optimizer = DesignOptimizer::GaussNewton;
    const double j0 = pf.evaluate(model, nullptr, nullptr).total();
    const double polishMargin = std::max(1e-3 * std::abs(res.threshold), 0.1 * res.margin);
    detail::PhaseResult pp = detail::optimiseDesignPhaseGaussNewton(
        model, pf, po, o.polishEvaluations, "3", "polish", t0, callback, progress,
        [](const sim::WeaveModel& m, IterationRecord& r) {
          const SeparationSummary s = separationForces(m);
          r.separating = s.separating;
          r.maxSeparation = s.max;
          return false;
        },
        [polishMargin](const sim::WeaveModel& m) { return maxInteriorForce(m, separationForces(m)) <= -polishMargin; });
    if (pp.cancelled) throw Cancelled();
    polished = "; polished without separation: J " + fmt(j0) + " -> " + fmt(pf.evaluate(model, nullptr, nullptr).total()) +
               " (" + pp.describe() + ")";
    res.stage.iterations += pp.evaluations;
  }
  eo.gradientTolerance = std::min(eo.gradientTolerance, 1e-9);
  sim::EquilibriumResult er = sim::solveEquilibrium(model, eo);
  if (!er.converged && er.gradientNorm < 1e-7) er.converged = true;  // stalled at the energy's precision
  res.after = separationForces(model);
  res.fitObjectiveAfter = fit.evaluate(model, nullptr, nullptr).total();
  res.stage.iterations += mo.evaluations;
  res.stage.converged = mo.converged && er.converged && mo.foundGood;
  res.stage.objective = penaltyObjective ? penaltyObjective->evaluate(model, nullptr, nullptr).total() : res.fitObjectiveAfter;
  res.stage.status = mo.status + (er0.converged ? "" : "; start equilibrium: " + er0.status) +
                     (er.converged ? "" : "; final equilibrium: " + er.status) + "; eps " + fmt(res.threshold) +
                     "; separating crossings " + std::to_string(res.before.separating) + " -> " +
                     std::to_string(res.after.separating) + ", max separation " + fmt(res.before.max) + " -> " +
                     fmt(res.after.max) + "; stage-II J " + fmt(res.fitObjectiveBefore) + " -> " +
                     fmt(res.fitObjectiveAfter) + polished;
  if (res.stalled) {
    std::string ids;
    double worst = 0;
    for (size_t k = 0; k < res.unclosable.size(); ++k) {
      if (k < 12) ids += (k ? ", " : "") + std::to_string(res.unclosable[k]);
      worst = std::max(worst, res.unclosableViolation[k]);
    }
    if (res.unclosable.size() > 12) ids += ", ...";
    res.stage.status += "; not closable by the design (for flipping): " + std::to_string(res.unclosable.size()) +
                        " crossings (" + ids + "), violation up to " + fmt(worst);
  }
  res.stage.seconds = since();
  return res;
}

}  // namespace weft::inverse
