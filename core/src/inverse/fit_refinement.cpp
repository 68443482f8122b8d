// Fit refinement after stages II/III and flipping (a weft extension; docs/inverse.md "Fit
// refinement"): iteratively reweighted least squares of the stage-II target term towards the max
// norm that sim_fit measures (reference-notes §10: the largest ribbon-corner distance / diagonal).
// Each round fixes per-sample weights w_i ~ (e_i / e_max)^p (mean 1) from the current ribbon-corner
// distances e_i, minimises the weighted stage-II J on the Gauss-Newton trust region at the final
// attraction weight (the weights are constants, so the adjoint gradient is exact), with the CG in
// the null space of the near-active contact rows df_n/dp (f_n > -0.1 |eps|; a stage-III design
// sits at a KKT point where any unconstrained step opens a constraint) and the trials that would
// make an interior crossing separate refused, and is kept only if the fit measure drops.
// Units: model units; objectives dimensionless after stage II's normalisations.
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
using Clock = std::chrono::steady_clock;

std::string fmt(double v, const char* f = "%.3g") {
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

struct State {
  Eigen::VectorXd p, x;
  std::vector<double> frames;
  void take(const sim::WeaveModel& m) {
    p = m.getDesign();
    x = m.getDoFs();
    frames = m.sourceFrames();
  }
  void restore(sim::WeaveModel& m) const {
    m.setDesign(p);
    m.setSourceFrames(frames);
    m.setDoFs(x);
  }
};

}  // namespace

std::vector<double> sampleCornerDistances(const sim::WeaveModel& model, const SurfaceQuery& surface,
                                          const DesignObjective& objective) {
  const auto& samples = objective.samples();
  const double ht = 0.5 * model.material().thickness;
  const int n = model.resolution();
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> owner;
  pts.reserve(samples.size() * 8);
  // per segment: normals and widths are computed once
  int lastSeg = -1;
  std::vector<Eigen::Vector3d> normals;
  std::vector<double> widths;
  for (size_t i = 0; i < samples.size(); ++i) {
    const int s = samples[i].first, v = samples[i].second;
    if (s != lastSeg) {
      normals = model.segmentNormals(s);
      widths = model.edgeWidths(s);
      lastSeg = s;
    }
    const auto& P = model.segmentPoints(s);
    for (int e : {v - 1, v}) {
      if (e < 0 || e >= n || e + 1 >= (int)P.size()) continue;
      const Eigen::Vector3d t = (P[e + 1] - P[e]).normalized();
      const Eigen::Vector3d& d2 = normals[e];
      const Eigen::Vector3d d1 = d2.cross(t).normalized();
      const double hw = 0.5 * widths[e];
      for (int sw : {-1, 1})
        for (int st : {-1, 1}) {
          pts.push_back(P[v] + sw * hw * d1 + st * ht * d2);
          owner.push_back((int)i);
        }
    }
  }
  std::vector<double> out(samples.size(), 0.0);
  const std::vector<ClosestPoint> cp = surface.closest(pts);
  for (size_t k = 0; k < pts.size(); ++k) out[owner[k]] = std::max(out[owner[k]], std::sqrt(cp[k].squaredDistance));
  return out;
}

std::vector<double> refinementSampleWeights(const std::vector<double>& e, double exponent, double blend) {
  std::vector<double> w(e.size(), 1.0);
  double emax = 0;
  for (double v : e) emax = std::max(emax, v);
  if (!(emax > 0) || e.empty()) return w;
  double sum = 0;
  for (size_t i = 0; i < e.size(); ++i) sum += (w[i] = std::pow(e[i] / emax, exponent));
  const double scale = (double)e.size() / sum;  // sum >= 1 (the largest term is 1)
  for (double& v : w) v = (1 - blend) + blend * scale * v;
  return w;
}

FitRefinementResult runFitRefinement(sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                                     const std::vector<Eigen::Vector3d>& targets, const FitRefinementOptions& o,
                                     const IterationCallback& callback, Progress* progress) {
  const Clock::time_point t0 = Clock::now();
  auto since = [&]() { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  FitRefinementResult res;
  model.setAttractionWeight(o.attractionWeight);
  sim::EquilibriumOptions eo;
  eo.fixedVariables = o.design.fixedDofs;
  eo.gradientTolerance = 1e-9;
  eo.maxIterations = 200;
  auto tightEquilibrium = [&]() {
    sim::EquilibriumResult er = sim::solveEquilibrium(model, eo);
    return er.converged || er.gradientNorm < 1e-7;  // stalled at the energy's precision
  };
  if (!tightEquilibrium()) {
    res.stage.status = "skipped: no equilibrium at the start";
    res.stage.seconds = since();
    return res;
  }
  // the unweighted stage-II objective, fresh and levelled as in stage II: what the report compares
  DesignObjective plain(model, surface, targets, o.design);
  if (o.design.levelWeights) detail::levelTargetWeight(plain, model, *surface);
  auto plainJ = [&]() { return plain.evaluate(model, nullptr, nullptr).total(); };
  auto fitOf = [&](const sim::WeaveModel& m) {
    if (o.simFit) return o.simFit(m);
    const std::vector<double> e = sampleCornerDistances(m, *surface, plain);
    return e.empty() ? 0.0 : *std::max_element(e.begin(), e.end());
  };
  // no crossing may separate that did not, nor separate more than it did; a crossing at f_n < 0 may
  // rise to -margin (1e-3 of the authors' threshold, so the tight final equilibrium cannot tip it)
  const SeparationSummary sep0 = separationForces(model);
  double scale = std::abs(contactThreshold(sep0.normalForce));
  if (!(scale > 0)) {
    std::vector<double> a;
    for (size_t c = 0; c < sep0.normalForce.size(); ++c)
      if (model.network().crossings()[c].valence == 4) a.push_back(std::abs(sep0.normalForce[c]));
    if (!a.empty()) {
      std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
      scale = a[a.size() / 2];
    }
  }
  const double margin = 1e-3 * scale;
  std::vector<double> allowed(sep0.normalForce.size());
  for (size_t c = 0; c < allowed.size(); ++c) allowed[c] = std::max(sep0.normalForce[c], -margin);
  auto feasible = [&](const sim::WeaveModel& m) {
    const SeparationSummary s = separationForces(m);
    for (size_t c = 0; c < s.normalForce.size(); ++c)
      if (m.network().crossings()[c].valence == 4 && s.normalForce[c] > allowed[c]) return false;
    return true;
  };
  res.simFitBefore = fitOf(model);
  res.objectiveBefore = plainJ();
  double bestFit = res.simFitBefore;
  State best;
  best.take(model);
  std::string log;
  std::vector<double> keptWeights;  // the last kept round's sample weights (accumulate)
  Stage2Options po = o.design;
  po.optimizer = DesignOptimizer::GaussNewton;
  // the near-active contact constraints (f_n > -band) are kept fixed to first order: the trust
  // region steps in the null space of their rows df_n/dp
  po.projectContactRows = true;
  const double band = 0.1 * scale;
  ContactWeights rowWeights;
  rowWeights.normal = 1;
  rowWeights.tangential = rowWeights.torque = 0;
  rowWeights.boundaryNormal = rowWeights.boundaryTangential = rowWeights.boundaryTorque = 0;
  rowWeights.thresholds.assign(model.numCrossings(), -band);
  for (int round = 1; round <= o.rounds; ++round) {
    if (progress && progress->cancelled()) throw Cancelled();
    if (o.design.timeBudgetSeconds > 0 && since() > o.design.timeBudgetSeconds) {
      log += "; time budget reached";
      break;
    }
    DesignObjective weighted(model, surface, targets, o.design);
    std::vector<double> w = refinementSampleWeights(sampleCornerDistances(model, *surface, weighted), o.exponent, o.blend);
    if (o.accumulate && keptWeights.size() == w.size()) {
      double sum = 0;
      for (size_t i = 0; i < w.size(); ++i) sum += (w[i] *= keptWeights[i]);
      if (sum > 0)
        for (double& v : w) v *= (double)w.size() / sum;
    }
    weighted.setSampleWeights(w);
    if (o.design.levelWeights) detail::levelTargetWeight(weighted, model, *surface);
    weighted.setConstraintRows(std::make_shared<ContactObjective>(model, rowWeights));
    detail::PhaseResult pr = detail::optimiseDesignPhaseGaussNewton(
        model, weighted, po, o.evaluationsPerRound, "refine", std::to_string(round), t0, callback, progress, {},
        feasible);
    if (pr.cancelled) throw Cancelled();
    res.stage.iterations += pr.evaluations;
    FitRefinementRound r;
    r.evaluations = pr.evaluations;
    const bool eq = tightEquilibrium();
    r.weightedObjective = weighted.evaluate(model, nullptr, nullptr).total();
    r.objective = plainJ();
    r.simFit = fitOf(model);
    r.accepted = eq && feasible(model) && r.simFit < bestFit;
    log += "; round " + std::to_string(round) + ": " + std::to_string(pr.evaluations) + " evaluations, J " +
           fmt(r.objective, "%.5g") + ", sim_fit " + fmt(r.simFit, "%.5g") + (r.accepted ? " kept" : " dropped") + " (" + pr.describe() + ")";
    res.rounds.push_back(r);
    if (!r.accepted) {
      best.restore(model);
      break;
    }
    best.take(model);
    bestFit = r.simFit;
    keptWeights = weighted.sampleWeights();
    ++res.acceptedRounds;
    if (pr.outOfTime) break;
  }
  best.restore(model);
  res.simFitAfter = bestFit;
  res.objectiveAfter = plainJ();
  res.stage.converged = true;
  res.stage.objective = res.objectiveAfter;
  res.stage.status = std::to_string(res.acceptedRounds) + " of " + std::to_string(res.rounds.size()) +
                     " rounds kept (exponent " + fmt(o.exponent) + (o.accumulate ? ", accumulated" : "") + "), sim_fit " + fmt(res.simFitBefore, "%.5g") +
                     " -> " + fmt(res.simFitAfter, "%.5g") + ", J " + fmt(res.objectiveBefore, "%.5g") + " -> " +
                     fmt(res.objectiveAfter, "%.5g") + log;
  res.stage.seconds = since();
  return res;
}

}  // namespace weft::inverse
