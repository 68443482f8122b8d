// Internal: one L-BFGS run of a design objective at equilibrium (the phase loop shared by stages
// II and III; reference-notes.md §7.2-§7.3). Bounds |kappa| <= 2 pi and L >= 0.125 min L
// (recomputed per call), warm-started equilibria with the first-order prediction, a failed
// equilibrium rejects the step (the objective returns a large value with the last good gradient),
// up to 3 restarts from the best design when NLopt gives up. Leaves the model at the best design
// and its equilibrium. Not installed.
#pragma once
#include <chrono>
#include <functional>
#include <string>

#include "weft/inverse/stages.hpp"

namespace weft::inverse::detail {

struct PhaseResult {
  int nloptResult = 0;
  int evaluations = 0, failures = 0, restarts = 0;
  bool cancelled = false, outOfTime = false;
  bool success = false;         // NLopt stopped on a tolerance
  bool iterationLimit = false;  // maxeval reached
  bool foundGood = false;       // at least one successful equilibrium
  bool goalReached = false;     // the inspector stopped the run (its design is kept)
  std::string optimizer = "lbfgs";  // or "gauss-newton"
  int hessianProducts = 0;      // Gauss-Newton Hessian-vector products (CG iterations)
  int rejectedSteps = 0;        // trust-region steps not accepted (including failed equilibria)
  int unstableRejected = 0;     // of which: the trial equilibrium was unstable (indefinite Hessian)
  int infeasibleRejected = 0;   // of which: the feasibility check refused the trial
  int branchRejected = 0;       // of which: the equilibrium left the predicted branch (maxStateDeviation)
  double finalRadius = 0;       // Gauss-Newton: the trust radius at the end (scaled variables)
  std::string describe() const;
};

// Called after every successful evaluation, at its equilibrium, with the record about to be
// reported (it may fill more fields); returning true stops the phase and keeps that design.
using PhaseInspector = std::function<bool(const sim::WeaveModel&, IterationRecord&)>;

// `options` supplies the optimiser (options.optimizer; the Gauss-Newton trust region needs an
// objective without a contact term), the equilibrium settings, fixed DoFs, relative tolerance and time budget
// (measured from t0); `maxEvaluations` bounds the objective evaluations.
PhaseResult optimiseDesignPhase(sim::WeaveModel& model, DesignObjective& objective, const Stage2Options& options,
                                int maxEvaluations, const std::string& stage, const std::string& phase,
                                std::chrono::steady_clock::time_point t0, const IterationCallback& callback,
                                Progress* progress, const PhaseInspector& inspect = {});

// The Gauss-Newton trust-region variant (what optimiseDesignPhase calls for
// DesignOptimizer::GaussNewton).
// `feasible` (optional) is checked at every trial equilibrium; a trial it refuses is a rejected
// step (stage III's polish: no step may make a crossing separate again).
using Feasibility = std::function<bool(const sim::WeaveModel&)>;
PhaseResult optimiseDesignPhaseGaussNewton(sim::WeaveModel& model, DesignObjective& objective,
                                           const Stage2Options& options, int maxEvaluations, const std::string& stage,
                                           const std::string& phase, std::chrono::steady_clock::time_point t0,
                                           const IterationCallback& callback, Progress* progress,
                                           const PhaseInspector& inspect = {}, const Feasibility& feasible = {});

// The stage-II weight levelling (reference-notes §7.4) of the objective's target weight at the
// model's current equilibrium: raised to the elastic term while the fit is poor (max distance
// > 3% of the diagonal), and to the regularisers when they exceed it.
void levelTargetWeight(DesignObjective& objective, const sim::WeaveModel& model, const SurfaceQuery& surface);

}  // namespace weft::inverse::detail
