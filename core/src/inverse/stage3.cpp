// Stage III: contact-force optimisation at equilibrium (Ren, Panetta et al. 2021 §5.3;
// reference-notes.md §8.2-§8.3, the authors' contact_optimization / level_contact_weight).
// After stage II (and flipping) the separation forces of the interior crossings are computed; if
// none separates (f_n > 0), the stage is skipped ("only where separation is detected", as the
// paper says; the authors' driver runs it unconditionally). Otherwise a fresh stage-II objective
// (new E0, l0, rl0, target weight 5e5 unlevelled) plus w_c C is minimised over the design with the
// stage-II adjoint and L-BFGS (design_phase.hpp) at attraction weight 1e-5, after levelling:
//   if E > C or T > C: the E and T weights are multiplied by C / max(E, T);
//   if R + S > C:      w_c is multiplied by (R + S) / C   (weighted term values).
// By default it stops at the first evaluated design without separating crossings (keeping it).
// eps = the 75th percentile of the separation forces (boundary crossings as 0) clamped to <= 0.
#include <algorithm>
#include <chrono>
#include <cstdio>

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
  ContactWeights cw = o.contact;
  cw.threshold = res.threshold;
  DesignObjective objective(model, surface, targets, o.design);
  objective.setContact(std::make_shared<ContactObjective>(model, cw), o.contactWeight);
  std::string levelled;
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
  detail::PhaseResult pr = detail::optimiseDesignPhase(model, objective, phaseOptions, o.maxIterations, "3", "1", t0,
                                                       callback, progress, inspect);
  if (pr.cancelled) throw Cancelled();
  std::string polished;
  if (pr.goalReached && o.polishEvaluations > 0) {
    // recover fit: the stage-II objective (no contact term) on the trust region, refusing any step
    // after which a crossing separates or comes within a margin of it (1e-3 |eps|, so that the
    // final tight equilibrium cannot tip a crossing at f_n ~ 0 over)
    DesignObjective fit(model, surface, targets, o.design);
    if (o.levelWeights) detail::levelTargetWeight(fit, model, *surface);
    Stage2Options po = o.design;
    po.optimizer = DesignOptimizer::GaussNewton;
    const double j0 = fit.evaluate(model, nullptr, nullptr).total();
    detail::PhaseResult pp = detail::optimiseDesignPhaseGaussNewton(
        model, fit, po, o.polishEvaluations, "3", "polish", t0, callback, progress,
        [](const sim::WeaveModel& m, IterationRecord& r) {
          const SeparationSummary s = separationForces(m);
          r.separating = s.separating;
          r.maxSeparation = s.max;
          return false;
        },
        [margin = 1e-3 * std::abs(res.threshold)](const sim::WeaveModel& m) {
          const SeparationSummary s = separationForces(m);
          for (size_t c = 0; c < s.normalForce.size(); ++c)
            if (m.network().crossings()[c].valence == 4 && s.normalForce[c] > -margin) return false;
          return true;
        });
    if (pp.cancelled) throw Cancelled();
    polished = "; polished without separation: J " + fmt(j0) + " -> " + fmt(fit.evaluate(model, nullptr, nullptr).total()) +
               " (" + pp.describe() + ")";
    res.stage.iterations += pp.evaluations;
  }
  eo.gradientTolerance = std::min(eo.gradientTolerance, 1e-9);
  sim::EquilibriumResult er = sim::solveEquilibrium(model, eo);
  if (!er.converged && er.gradientNorm < 1e-7) er.converged = true;  // stalled at the energy's precision
  res.after = separationForces(model);
  res.stage.iterations += pr.evaluations;
  res.stage.converged = (pr.success || pr.goalReached) && er.converged && pr.foundGood;
  res.stage.objective = objective.evaluate(model, nullptr, nullptr).total();
  res.stage.status = pr.describe() + (er0.converged ? "" : "; start equilibrium: " + er0.status) +
                     (er.converged ? "" : "; final equilibrium: " + er.status) + "; eps " + fmt(res.threshold) +
                     (levelled.empty() ? "" : "; levelled: " + levelled) + "; separating crossings " +
                     std::to_string(res.before.separating) + " -> " + std::to_string(res.after.separating) +
                     ", max separation " + fmt(res.before.max) + " -> " + fmt(res.after.max) + polished;
  res.stage.seconds = since();
  return res;
}

}  // namespace weft::inverse
