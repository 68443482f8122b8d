// Inverse design stages on a sim::WeaveModel (Ren, Panetta et al. 2021; reference-notes.md §6-§7).
//
// Stage I   minimises F(x, p) = E_elastic / E0 + rw / l0 * sum L + sw * 1/2 sum (dkb)^2 over the
//           state and the design together, crossings pinned at the graph nodes, terminal-edge and
//           segment rest lengths bounded below. Newton on [x; p] with the same Hessian modification
//           as the equilibrium solver.
// Stage II  minimises J(p) = E(x*(p), p) / E0 + beta / l0^2 T(x*) + rw / rl0 sum L + sw S(p)
//           at equilibrium x*(p); exact adjoint gradient; NLopt L-BFGS with bounds; equilibria
//           warm-started by the first-order prediction from the stored factorisation; the
//           equilibrium attraction weight scheduled [100, 10^-1.5, 1e-5] with weight levelling.
// Stage III runs only if an interior crossing separates after stage II, at attraction 1e-5, and
//           by default minimises a fresh J(p) subject to no interior crossing separating
//           (augmented Lagrangian on the Gauss-Newton trust region, Stage3Method::Constrained);
//           the authors' J(p) + w_c C(x*(p), p) (C the contact objective of
//           weft/inverse/contact.hpp, contact-weight levelling of reference-notes §8.3) is
//           Stage3Method::Penalty.
// Fit refinement (a weft extension, runFitRefinement): stage II's objective with its centreline
//           samples reweighted towards the worst ribbon corners, contact rows held to first order,
//           a round kept only if sim_fit drops.
// Units: model units; objectives are dimensionless after the normalisations.
#pragma once
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "weft/progress.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/inverse/contact.hpp"
#include "weft/inverse/regularization.hpp"
#include "weft/surface_query.hpp"

namespace weft::inverse {

struct IterationRecord {
  std::string stage, phase;
  int iteration = 0;
  double seconds = 0;
  double objective = 0, elastic = 0, target = 0, regularization = 0, smoothing = 0, contact = 0;
  double gradientNorm = 0;
  double simFit = -1;  // < 0: not evaluated at this iteration
  int separating = -1;        // separating interior crossings (stage III; < 0: not evaluated)
  double maxSeparation = -1;  // largest separation force (stage III; < 0: not evaluated)
  // largest distance (model units) between a rod vertex of this evaluation's equilibrium and its
  // first-order prediction from the previous accepted equilibrium (< 0: no prediction available)
  double stateDeviation = -1;
};
using IterationCallback = std::function<void(const IterationRecord&)>;

struct StageResult {
  bool converged = false;
  std::string status;
  // stage II: the fit measure (Stage2Options::simFit) at the start and the end, and whether the
  // end is worse (< 0: not measured)
  double fitBefore = -1, fitAfter = -1;
  bool fitWorse = false;
  int iterations = 0;
  double seconds = 0;
  double objective = 0;
};

// Rest lengths from the closest-point projection of the straight rods onto the target and rest
// curvatures from the projected polylines' geodesic curvature (reference-notes.md §6.1).
void initializeDesignFromSurface(sim::WeaveModel& model, const SurfaceQuery& surface);

struct Stage1Options {
  double restLengthWeight = 0.001;  // rw (the authors' driver); the simulation-core issue's figures use 0.1
  double smoothingWeight = 0.01;    // sw (the authors' driver); issue figures use 10
  double gradientTolerance = 1e-7;  // on the free part of the normalised gradient
  int maxIterations = 500;
  double lengthBoundFactor = 0.01;  // lengths >= factor x initial minimum edge rest length
  std::vector<int> extraFixedDofs;  // more x indices to pin (e.g. boundary crossings)
  // Straight strips (weft design --straight): the rest curvatures are set to zero and held there;
  // only the rest lengths are design variables (stock strips, as traditional kagome weaving).
  bool straight = false;
  // Factorisation of the stage-I Newton system; Auto = the rule in stage1.cpp (measured).
  sim::LinearSolverKind solver = sim::LinearSolverKind::Auto;
  // Metric M of the Hessian modification H + tau M (docs/inverse.md "Stage I"):
  //  Mass: the authors' (lumped mass on x, the shortest segment length on p, times
  //    max|diag H| / max M). Its p entries are 1e4-1e5x the x masses, so the shift an indefinite
  //    x block needs can freeze the design: on the bunny (resolution 8) |dp| ~1e-8 for hundreds of
  //    iterations, 500 iterations without converging;
  //  HessianDiagonal: M = |diag H| per variable (Marquardt scaling): every variable damped by the
  //    same fraction of its own curvature (bunny: converged in 131 iterations, same minimum as
  //    Mass on the eight reference models in 0.4-1.1x its iterations);
  //  Auto (default): Mass until it has damped the design variables by more than
  //    frozenDesignDamping for frozenDesignIterations consecutive iterations, then HessianDiagonal
  //    for the rest of the stage (so a run that never stalls is the authors' path, bit for bit).
  enum class Metric { Auto, HessianDiagonal, Mass };
  Metric metric = Metric::Auto;
  // the damping of the design block: tau x (its shift) / max|diag H_pp| (the reference models at
  // resolution 20: above 1000 for at most 7 consecutive iterations at the start; the bunny: 49)
  double frozenDesignDamping = 1e3;
  int frozenDesignIterations = 12;
};

StageResult runStage1(sim::WeaveModel& model, const Stage1Options& options, const IterationCallback& callback,
                      Progress* progress);

// Optimiser of the stage-II phases: NLopt's L-BFGS with bounds, or a trust-region Newton-CG
// (Steihaug) on the Gauss-Newton Hessian of J (DesignObjective::gaussNewtonProduct).
enum class DesignOptimizer { Lbfgs, GaussNewton };

// Where an interrupted stage II stands after a finished phase, so that a checkpoint can continue it
// exactly: the phases done, the objective's normalisations (fixed when the stage started) and its
// levelled target weight (levelling compounds across phases).
struct Stage2Progress {
  int phasesDone = 0;  // 0 = a fresh start
  double e0 = 1, l0 = 1, rl0 = 1, targetWeight = 0;
  int evaluations = 0;
  double seconds = 0;
  bool converged = true;  // every phase so far converged
};

struct Stage2Options {
  // Gauss-Newton by default: measured 2-5x less CPU than L-BFGS on sphere_1, simple_hemoglobin_5_1,
  // regular_torus_1 and small_pseudo_sphere_1 at equal or better sim_fit except the pseudosphere
  // (README "Status and limitations")
  DesignOptimizer optimizer = DesignOptimizer::GaussNewton;
  double targetWeight = 5e5;        // beta (divided by l0^2)
  double restLengthWeight = 0.1;    // rw (divided by rl0)
  double smoothingWeight = 10;      // sw
  double jointWeight = 0.01;        // crossing share of the target-fitting term
  std::vector<double> attractionSchedule{100.0, 0.031622776601683794, 1e-5};
  bool levelWeights = true;
  int maxIterationsPerPhase = 200;
  double relativeTolerance = 1e-6;  // L-BFGS stops when J changes less than this (relative)
  // Gauss-Newton: a phase that is not the schedule's last stops once its (scaled, free) gradient
  // fell by this factor (the authors' Knitro optimality tolerance 1e-2): those phases only move the
  // design towards the final attraction weight's problem; the last phase runs to convergence.
  double intermediatePhaseGradientReduction = 1e-2;
  // set by runStage2 per phase (1e-12 = to convergence); not a user option
  double phaseGradientReduction = 1e-12;
  int equilibriumIterations = 50;  // per design evaluation (the authors: 25 with a 2nd-order prediction)
  double equilibriumTolerance = 1e-7;
  std::vector<int> fixedDofs;       // x indices pinned in every equilibrium
  bool straight = false;            // rest curvatures held at zero (bounds 0..0), as Stage1Options
  std::vector<int> featureCrossings;
  double featureMultiplier = 1;
  double timeBudgetSeconds = 0;     // 0 = none
  Stage2Progress resume;            // continue after resume.phasesDone phases (a checkpoint)
  // called after every phase but the last with the state to resume from (the model holds the
  // phase's accepted design and equilibrium)
  std::function<void(const Stage2Progress&)> onPhaseEnd;
  double initialRadius = 0;         // Gauss-Newton trust radius at the start (scaled; 0 = 0.1 sqrt(n))
  // Gauss-Newton: a trial step whose equilibrium lies farther than this many ribbon widths from
  // its first-order prediction -H^-1 E_xp dp (at any rod vertex) is rejected and the radius shrunk:
  // the equilibrium jumped to another branch (a crossing snapping round), where the Gauss-Newton
  // model, built on the linearised state, says nothing and J(p) depends on the path. 0 = off.
  double maxStateDeviation = 0.5;
  // Gauss-Newton: keep the objective's contact Jacobian rows a_k (DesignObjective::
  // setConstraintRows) fixed to first order: the CG runs in the null space of those rows (a_k . dp
  // = 0), so a step cannot open a near-active contact constraint (the fit refinement). Not a user
  // option.
  bool projectContactRows = false;
  // The fit measure stage II reports at its start and end (the pipeline may pass sim_fit; empty =
  // the largest ribbon-corner distance at the centreline samples): when the stage ends worse than
  // it started its status says so (StageResult::fitWorse) and the caller may keep the earlier design.
  std::function<double(const sim::WeaveModel&)> simFit;
};

StageResult runStage2(sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                      const std::vector<Eigen::Vector3d>& crossingTargets, const Stage2Options& options,
                      const IterationCallback& callback, Progress* progress);

// The stage-II objective at the model's current (x, p), exposed for tests: value, and the partial
// derivatives with respect to x and p (not the total derivative).
struct DesignObjectiveParts {
  double elastic = 0, target = 0, restLength = 0, smoothing = 0;
  double contact = 0;  // weighted contact term (stage III only; 0 otherwise)
  double total() const { return elastic + target + restLength + smoothing + contact; }
};

class DesignObjective {
 public:
  DesignObjective(const sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                  const std::vector<Eigen::Vector3d>& crossingTargets, const Stage2Options& options);
  DesignObjectiveParts evaluate(const sim::WeaveModel& model, Eigen::VectorXd* gx, Eigen::VectorXd* gp) const;
  // Exact adjoint gradient dJ/dp at an equilibrium of `model` (factorises the Hessian itself).
  Eigen::VectorXd adjointGradient(sim::WeaveModel& model, DesignObjectiveParts* parts,
                                  const std::vector<int>& fixedDofs) const;
  // First-order equilibrium prediction dx = -H^-1 Hxp dp from the last adjointGradient() call's
  // factorisation (empty vector if there is none).
  Eigen::VectorXd predictStateChange(const Eigen::VectorXd& dp) const;
  // Gauss-Newton Hessian of J(p) applied to v, at the equilibrium and with the factorisation of the
  // last adjointGradient() call (empty vector if there is none):
  //   a (E_pp - E_px H^-1 E_xp) v   (exact: the Hessian of E(x*(p), p), since E_x = 0 there)
  // + D^T W D v, D = dx*/dp = -H^-1 E_xp, W = d2T/dx2 (the distance to the target changes only
  //   along the normal of the closest face: W = w (I - dP/dx)); the Gauss-Newton part is that
  //   T_x . d2x*/dp2 is dropped
  // + sw d2S/dp2 v (exact; the rest-length term is linear).
  // + w_c sum_k w_n,k a_k a_k^T v for stage III's active normal contact terms (f_n,k > eps_k),
  //   a_k = df_n,k/dp = d_p f_n,k - E_px H^-1 d_x f_n,k the total derivative at equilibrium
  //   (Gauss-Newton: the f_n second derivatives are dropped; the tangential and torque terms are
  //   not modelled).
  // Two solves with the stored factorisation per product (the a_k are formed once per
  // adjointGradient() call, one solve each).
  Eigen::VectorXd gaussNewtonProduct(const Eigen::VectorXd& v) const;
  // The a_k of the last adjointGradient() call and their crossings (empty without a contact term
  // or with contactGaussNewton() false).
  const std::vector<Eigen::VectorXd>& contactJacobianRows() const { return m_contactRows; }
  const std::vector<int>& contactJacobianCrossings() const { return m_contactRowCrossing; }
  bool& contactGaussNewton() { return m_contactGaussNewton; }
  // The target term's Hessian in x applied to dx (beta/l0^2 W dx, W as above), at the state of the
  // last adjointGradient() call.
  Eigen::VectorXd targetHessianProduct(const Eigen::VectorXd& dx) const;
  // Whether the last adjointGradient() call found the equilibrium Hessian indefinite (an unstable
  // equilibrium; the adjoint then used a shifted matrix).
  bool lastHessianIndefinite() const { return m_lastShifted; }
  double& targetWeight() { return m_targetWeight; }
  double& elasticWeight() { return m_elasticWeight; }  // multiplies E / E0 (1 unless levelled)
  double e0() const { return m_E0; }
  double l0() const { return m_l0; }
  double rl0() const { return m_rl0; }
  // the normalisations of a stage started earlier (Stage2Progress)
  void restoreNormalisation(double e0, double l0, double rl0) {
    m_E0 = e0;
    m_l0 = l0;
    m_rl0 = rl0;
  }
  // Stage III: adds weight x C(x, p) to the objective (value, partial gradients and so the adjoint).
  void setContact(std::shared_ptr<const ContactObjective> contact, double weight) {
    m_contact = std::move(contact);
    m_contactWeight = weight;
  }
  double& contactWeight() { return m_contactWeight; }
  // The fit refinement's per-sample weights (runFitRefinement): the target term's centreline
  // samples (samples(), in this order) are weighted w_i x the uniform sample weight; empty =
  // uniform (every w_i = 1). Constants of the objective, so the adjoint gradient stays exact.
  void setSampleWeights(std::vector<double> weights);
  // Constraint rows without a contact term in J: adjointGradient() then also forms the rows a_k
  // (contactJacobianRows()) of the normal terms `rows` finds active (f_n,k > eps_k), with weight 0
  // in the Gauss-Newton product (the fit refinement keeps them fixed to first order,
  // Stage2Options::projectContactRows). Ignored while a weighted contact term is set.
  void setConstraintRows(std::shared_ptr<const ContactObjective> rows) { m_constraintRows = std::move(rows); }
  const std::vector<double>& sampleWeights() const { return m_sampleScale; }
  // (segment, rod vertex) of the centreline samples of the target term
  const std::vector<std::pair<int, int>>& samples() const { return m_samples; }

 private:
  double sampleWeight(size_t i) const { return m_sampleScale.empty() ? m_sampleWeight : m_sampleWeight * m_sampleScale[i]; }
  std::shared_ptr<const SurfaceQuery> m_surface;
  std::vector<Eigen::Vector3d> m_targets;
  std::vector<std::pair<int, int>> m_samples;  // (segment, rod vertex) of free centreline vertices
  std::vector<int> m_sampleDof;                // their first x index
  std::vector<double> m_crossingWeight;
  double m_sampleWeight = 0;
  std::vector<double> m_sampleScale;  // per-sample multipliers (setSampleWeights); empty = 1
  double m_E0 = 1, m_l0 = 1, m_rl0 = 1;
  double m_targetWeight = 5e5, m_restLengthWeight = 0.1, m_smoothingWeight = 10;
  double m_elasticWeight = 1;
  std::shared_ptr<const ContactObjective> m_contact;
  std::shared_ptr<const ContactObjective> m_constraintRows;
  double m_contactWeight = 0;
  bool m_contactGaussNewton = true;
  mutable std::vector<Eigen::VectorXd> m_contactRows;  // a_k (design space)
  mutable std::vector<double> m_contactRowWeight;      // w_c w_n,k
  mutable std::vector<int> m_contactRowCrossing;
  std::shared_ptr<DesignRegularization> m_reg;
  // kept between calls: the symbolic analysis is reused, and the last factorisation serves the
  // warm-start prediction of the next equilibrium
  mutable std::unique_ptr<sim::SymmetricSolver> m_solver;
  mutable sim::HessianBlocks m_blocks;
  mutable bool m_factorised = false;
  mutable bool m_lastShifted = false;
  mutable std::vector<int> m_fixed;
  Eigen::VectorXd m_crossingDiag;            // d2T/dx2 of the crossing-to-node term per x DoF, unscaled
  // d2T/dx2 per surface sample, unscaled: w (I - dP/dx) at the last adjointGradient() state (I - n n^T
  // w n n^T on a face interior, I - e e^T on an edge, I at a vertex)
  mutable std::vector<Eigen::Matrix3d> m_sampleHess;
  Eigen::SparseMatrix<double> m_smoothHess;  // d2S/dp2 (upper triangle), unweighted
};

// Separation forces of the interior crossings (reference-notes §8.1; defined in flipping.cpp).
struct SeparationSummary {
  std::vector<double> normalForce;  // per crossing (0 for boundary crossings)
  double total = 0;                 // sum of the positive parts (interior crossings)
  double max = 0;                   // largest positive part (0 if none)
  int separating = 0;               // interior crossings with normal force > 0
};
SeparationSummary separationForces(const sim::WeaveModel& model);

// Stage III's formulation:
//  Constrained (default): minimise the stage-II objective J(p) (fresh, levelled as in stage II)
//    subject to f_n,k(x*(p), p) <= -margin at every interior crossing, by an augmented Lagrangian
//    J + 1/(2 mu) sum_k ((lambda_k + mu c_k)_+^2 - lambda_k^2), c_k = f_n,k + margin, each
//    subproblem on the Gauss-Newton trust region with the Gauss-Newton model of the active
//    constraint terms (DesignObjective::gaussNewtonProduct); lambda_k <- (lambda_k + mu c_k)_+
//    after each, mu x10 when the largest violation fell less than 4x. Keeps the feasible design
//    (no interior crossing separating) with the lowest J.
//  Penalty: the authors' formulation (reference-notes §8.3): J + w_c C with C the contact objective
//    (normal activation above eps, tangential force), levelled, on `optimizer`.
enum class Stage3Method { Constrained, Penalty };

struct Stage3Options {
  // weights of J, equilibrium settings, fixed DoFs, features, time budget (attractionSchedule and
  // maxIterationsPerPhase are not used)
  Stage2Options design;
  double attractionWeight = 1e-5;
  double contactWeight = 5e6;  // w_c before levelling
  ContactWeights contact;      // normal 10, tangential 1, torque 0; boundary 0
  bool automaticThreshold = true;  // eps = contactThreshold(separation forces), else contact.threshold
  bool levelWeights = true;
  int maxIterations = 200;
  // Stop as soon as an evaluated design has no separating interior crossing (the paper's goal for
  // this stage) and keep it, instead of trading more fit for lower contact forces.
  bool stopWhenSeparated = true;
  Stage3Method method = Stage3Method::Constrained;
  // Penalty method: L-BFGS, or the Gauss-Newton trust region (the Hessian model has the active
  // normal contact terms, not the tangential ones). The constrained method always uses the trust
  // region.
  DesignOptimizer optimizer = DesignOptimizer::Lbfgs;
  // Constrained method: margin = marginFraction x |eps| (eps the authors' threshold above, or the
  // median |f_n| of the interior crossings if eps = 0); evaluations per subproblem; subproblem
  // relative tolerance; at most this many multiplier updates (maxIterations bounds the total).
  double marginFraction = 0.01;
  int innerEvaluations = 25;
  double innerTolerance = 1e-5;
  int outerIterations = 12;
  // Constrained method: infeasibility. When the largest violation has not fallen by
  // stallReduction (10%) in stallSubproblems consecutive subproblems (mu risen 10x in each), the
  // constraints that stay violated are taken as not closable by the design: the augmented
  // Lagrangian stops (status "stalled"), Stage3Result::unclosable lists them, and the pipeline's
  // flipping takes over. 4: the duck at resolution 20 had one crossing stuck through 3 subproblems
  // before it closed; the bunny's stayed at 2.13e-5 through 12 (mu 7.5e9 -> 7.5e20). 0 = off.
  int stallSubproblems = 4;
  double stallReduction = 0.1;
  // Constrained method: the first penalty (mu/2) sum c_+^2 is this multiple of J (mu's start), and
  // the first subproblem's trust radius (scaled variables; 0 = the stage-II default 0.1 sqrt(n)).
  double initialPenaltyRatio = 1;
  double initialRadius = 0;
  // After the goal is reached: up to this many evaluations of the stage-II objective (no contact
  // term) on the Gauss-Newton trust region, rejecting every step after which a crossing separates,
  // to win back the fit the contact term cost (0 = off).
  int polishEvaluations = 60;
};

struct Stage3Result {
  StageResult stage;  // status "skipped: no separating crossings" when it did not run
  bool skipped = false;
  SeparationSummary before, after;
  double threshold = 0, contactWeight = 0;  // eps; w_c after levelling (constrained: the last mu)
  double margin = 0;                         // constrained: the constraint margin
  // constrained: the interior crossings still violating f_n <= -margin when the augmented
  // Lagrangian stalled (empty unless it stalled), and their violations f_n + margin
  std::vector<int> unclosable;
  std::vector<double> unclosableViolation;
  bool stalled = false;
  double fitObjectiveBefore = 0, fitObjectiveAfter = 0;  // stage-II J (fresh, levelled) at start and end
};

Stage3Result runStage3(sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                       const std::vector<Eigen::Vector3d>& crossingTargets, const Stage3Options& options,
                       const IterationCallback& callback, Progress* progress);

// Fit refinement (a weft extension, docs/inverse.md "Fit refinement"): stage II's J is a sum of
// squares over centreline samples, while sim_fit is the largest distance of a ribbon corner, so the
// last stages can end with a few regions off the surface that J hardly sees. A few rounds of
// iteratively reweighted least squares towards the max norm: each round sets the target term's
// sample weights w_i proportional to (e_i / e_max)^exponent (e_i the largest distance of the
// ribbon corners at sample i, weights normalised to mean 1 so the total target weight is
// unchanged; blended with uniform weights by `blend`), then runs the Gauss-Newton trust region on
// that objective at the final attraction weight, refusing every trial after which an interior
// crossing separates that did not (or separates more than it did). A round is kept only if the
// fit measure (`simFit`) drops; otherwise the design goes back to the round's start and it stops.
struct FitRefinementOptions {
  Stage2Options design;  // weights, equilibrium settings, fixed DoFs, features, time budget
  double attractionWeight = 1e-5;
  int rounds = 3;                // 0 = off
  int evaluationsPerRound = 20;
  double exponent = 4;
  double blend = 1;              // w = (1 - blend) + blend x normalised (e_i / e_max)^exponent
  // false: each round's weights from its start's distances alone; true: the product with the last
  // kept round's weights, renormalised to mean 1 (Lawson's algorithm for the max norm)
  bool accumulate = false;
  // the fit measure a round must lower (the pipeline passes sim_fit); empty = the largest
  // ribbon-corner distance at the centreline samples (model units)
  std::function<double(const sim::WeaveModel&)> simFit;
};

struct FitRefinementRound {
  double objective = 0;          // the unweighted stage-II J (fresh at the refinement's start)
  double weightedObjective = 0;  // the round's weighted J at its end
  double simFit = 0;
  int evaluations = 0;
  bool accepted = false;
};

struct FitRefinementResult {
  StageResult stage;
  double simFitBefore = 0, simFitAfter = 0;
  double objectiveBefore = 0, objectiveAfter = 0;  // unweighted stage-II J
  std::vector<FitRefinementRound> rounds;
  int acceptedRounds = 0;
};

FitRefinementResult runFitRefinement(sim::WeaveModel& model, std::shared_ptr<const SurfaceQuery> surface,
                                     const std::vector<Eigen::Vector3d>& crossingTargets,
                                     const FitRefinementOptions& options, const IterationCallback& callback,
                                     Progress* progress);

// Per centreline sample of `objective` (DesignObjective::samples()): the largest distance (model
// units) from the target of the ribbon's surface corners (x +- w/2 d1 +- t/2 d2) at that rod
// vertex, over its one or two rod edges.
std::vector<double> sampleCornerDistances(const sim::WeaveModel& model, const SurfaceQuery& surface,
                                          const DesignObjective& objective);

// The refinement's sample weights from those distances: (1 - blend) + blend x N r_i^exponent /
// sum_j r_j^exponent, r_i = e_i / max e (mean 1; all 1 when every e_i is 0).
std::vector<double> refinementSampleWeights(const std::vector<double>& cornerDistances, double exponent, double blend);

}  // namespace weft::inverse
