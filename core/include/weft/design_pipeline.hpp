// The design pipeline behind `weft design` and the UI's "Run design": inputs -> ribbon network ->
// topology design -> stages I-III and flipping -> metrics -> design.json, report.json,
// convergence.csv, weave.obj. One options struct, filled by the CLI and edited by the UI.
#pragma once
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"
#include "weft/progress.hpp"
#include "weft/resolution.hpp"
#include "weft/ribbon_network.hpp"

namespace weft {

struct ConvergenceRow;

// Stage II's relative stopping tolerance (DesignOptions::stage2Tolerance = 0): at a given
// resolution, and when the resolution is chosen from an accuracy.
constexpr double kStage2Tolerance = 1e-6, kAccuracyStage2Tolerance = 1e-5;

struct DesignOptions {
  std::string targetPath;      // target surface OBJ
  std::string graphPath;       // topology graph OBJ
  int resolution = 20;         // rod edges per segment (>= 5)
  // > 0: choose the resolution instead: the lowest in [5, 40] whose predicted discretisation sag
  // (weft/resolution.hpp; a fraction of the bbox diagonal, like sim_fit) is <= accuracy.
  double accuracy = 0;
  double width = 0;            // model units; 0 = default (a third of the median graph edge)
  double thickness = 0;        // model units; 0 = 0.07 x width
  double widthMm = 0;          // physical ribbon width (mm); sets the scale when sizeMm = 0
  double thicknessMm = 0;      // physical thickness (mm)
  double sizeMm = 0;           // physical size of the target's largest extent; 0 = from widthMm, else 250
  std::set<std::string> stages{"1", "2", "3", "flip"};  // which stages to run ("none" = topology only)
  int threads = 0;             // 0 = all cores
  std::string initDesign;      // --init: warm-start from an earlier design on the same graph
  double youngModulus = 2000, poisson = 0.3;
  bool variableWidth = false;  // width between widthScale[0] and widthScale[1] x width by crossing density
  double widthScale[2] = {1.0, 1.0};
  bool fixBoundary = false;    // pin the positions of crossings of valence < 4
  std::vector<int> featureCrossings;  // crossings weighted x featureMultiplier in the target fit
  double featureMultiplier = 100;
  double featureJointWeight = 0.01;   // crossing share of the target fit when features are used
  std::string initialDesign = "surface";  // stage-I start: "surface" (projected, geodesic) or "straight"
  double stage1RestLengthWeight = 0.001, stage1SmoothingWeight = 0.01;
  int stage1MaxIterations = 500;
  std::string stage1Solver = "auto";  // auto, cholmod, ldlt, supernodal (benchmarking the stage-I factorisation)
  int stage2MaxIterationsPerPhase = 200;
  // Stage II: an accepted step that lowers J by less than this fraction of
  // |J| counts as a stall, 3 in a row end the phase (Stage2Options::relativeTolerance). 0 =
  // automatic: 1e-5 when the resolution comes from `accuracy` (the default job: the last 1e-6-steps
  // of a phase move sim_fit by ~1 % at several times the cost, docs/inverse.md "Stopping
  // tolerance"), 1e-6 at a given resolution (the Table 1 setting).
  double stage2Tolerance = 0;
  // Stage-II optimiser: "lbfgs" (NLopt L-BFGS with bounds) or "gauss-newton" (trust-region
  // Newton-CG on the Gauss-Newton Hessian of J). Stage III always uses L-BFGS.
  std::string optimizer = "gauss-newton";
  // stage III: "constrained" (min J s.t. no interior crossing separates; augmented Lagrangian on
  // the Gauss-Newton trust region) or "penalty" (the authors' J + w_c C)
  std::string stage3Method = "constrained";
  double stage3Margin = 0.01;  // constrained: f_n <= -margin, margin = this x |eps| (the authors' threshold)
  // constrained: the first penalty is this multiple of J (the augmented Lagrangian's mu at the start)
  double stage3InitialPenalty = 1;
  std::string stage3Optimizer = "lbfgs";  // stage III penalty method: "lbfgs" or "gauss-newton"
  int stage3MaxIterations = 200;
  // Order of the last two stages: true = 1, 2, 3, flip (default; flipping then only acts where
  // stage III left separation), false = 1, 2, flip, 3. Measured on simple_hemoglobin_5_1 at
  // resolution 10 from one stage-II checkpoint: 3 first ends at sim_fit 0.0080 in 47 s, flip first
  // at 0.0089 in 97 s (README, Status).
  bool stage3BeforeFlip = true;
  // With stage3BeforeFlip and both stages requested: when stage III has separating crossings to
  // close, also run flipping then stage III from the same stage-II state and keep the design with
  // the lower sim_fit (both end without separation or with the fewest the stages left). Measured
  // on ducko_v2_1 at resolution 20 (docs/inverse.md "Stage order"): stage III first 0.0082, flipping
  // first 0.0077; costs the second order's time where stage III runs.
  bool bothOrders = true;
  int maxFlips = 10;  // flipping: accepted flips at most (trials at most 2.5x this)
  // Fit refinement after the last stage (with stage II requested; inverse::runFitRefinement,
  // docs/inverse.md "Fit refinement"): rounds of the stage-II objective with its centreline
  // samples reweighted ~ (corner distance / max)^exponent, each kept only if sim_fit drops and no
  // crossing separates that did not. 0 rounds = off.
  int refineRounds = 3;
  int refineEvaluations = 20;  // per round
  double refineExponent = 4;
  bool refineAccumulate = false;  // each round's weights x the last kept round's (Lawson)
  double timeBudgetSeconds = 0;  // budget of stage II and, separately, of stage III (0 = none)
  // Checkpointing: after every stage the current design is written here (atomically); with
  // `resume`, a checkpoint found here is loaded and the stages it already finished are skipped.
  std::string checkpointPath;
  bool resume = false;
  // Live convergence (the UI's plot): called on the running thread with every row as it is added
  // to DesignRun::convergence; sim_fit is evaluated for it at most twice a second when the stage
  // did not (the stored rows are unchanged). Not serialised.
  std::function<void(const ConvergenceRow&)> onIteration;
};

// A comma list of crossing ids ("12,227"; blanks allowed) as `weft design --features` and the UI's
// "Feature crossings" take it; throws InputError naming `what` on anything else. The ids are
// range-checked against the graph when the design runs.
std::vector<int> parseCrossingIds(const std::string& text, const std::string& what);

// Options serialised into design.json ("parameters") and read back (for --resume / reloading).
nlohmann::json designOptionsJson(const DesignOptions& options);

// Rebuilds the simulation of a saved design (inputs re-read from the paths in design.json and
// checked against their hashes) and returns the equilibrium residual of the stored state: loading a
// design reproduces its equilibrium without re-optimising. Throws InputError on mismatches.
struct ReloadCheck {
  double gradientNorm = 0;        // |grad E| at the stored x (small: it is an equilibrium)
  double maxPointDeviation = 0;   // largest centreline point difference after re-solving
  int newtonIterations = 0;       // Newton iterations the re-solve needed
  bool converged = false;
};
ReloadCheck checkDesignReload(const Design& design);

struct StageReport {
  bool ran = false;
  double seconds = 0;
  double cpuSeconds = 0;  // this process's CPU seconds in the stage (all threads; see weft/timing.hpp)
  int iterations = 0;
  double objective = 0;
  double simFit = 0;
  bool converged = false;
  std::string status;  // short human-readable outcome
};

// One row of convergence.csv.
struct ConvergenceRow {
  std::string stage, phase;
  double seconds = 0, objective = 0, elastic = 0, target = 0, regularization = 0, smoothing = 0,
         contact = 0, simFit = 0, gradientNorm = 0;
  int separating = -1;        // stage III rows: separating interior crossings (-1: not evaluated)
  double maxSeparation = -1;  // stage III rows: largest separation force (-1: not evaluated)
};

// Separation forces around stage III (interior crossings; reference-notes.md §8.1).
struct StageSeparation {
  bool skipped = false;  // no interior crossing separated: stage III did not optimise
  int separatingBefore = 0, separatingAfter = 0;
  double maxBefore = 0, maxAfter = 0, totalBefore = 0, totalAfter = 0;
  double threshold = 0, contactWeight = 0;  // eps and the levelled contact weight
};

struct DesignRun {
  Design design;
  std::shared_ptr<RibbonNetwork> network;
  std::shared_ptr<TriangleMesh> target;
  StageReport stage1, stage2, stage3, flip, refine;
  ResolutionChoice resolutionChoice;  // accuracy = 0 when the resolution was given
  double discretisationError = 0;     // measured sag of the final centrelines / bbox diagonal
  std::vector<ConvergenceRow> convergence;
  double totalSeconds = 0;
  double totalCpuSeconds = 0;  // CPU seconds of this process during runDesign (all threads)
  int threads = 1;
  bool forcesComputed = false;        // crossing separation forces evaluated (optimised designs)
  std::vector<int> flippedCrossings;  // over/under flips kept by the flip stage
  int separatingBefore = 0;           // separating crossings before flipping
  StageSeparation stage3Separation;
  // --init with a design of another resolution: its rest shape was transferred to this one
  // (weft/sim/design_transfer.hpp) and the equilibrium re-solved; 0 otherwise
  int initResolution = 0;
  bool equilibriumConverged = true;  // that re-solve (stages none or from stage II)
  std::string equilibriumStatus;
};

// Runs the pipeline; throws InputError on bad inputs or options. Progress may be null.
DesignRun runDesign(const DesignOptions& options, Progress* progress);

// report.json content (DESIGN.md §5 contract fields and more).
nlohmann::json designReportJson(const DesignRun& run);

// Writes design.json, report.json, convergence.csv and weave.obj into `dir` (created if needed)
// as one set: all four replace the previous files, or (on any error) none does.
void writeDesignOutputs(const DesignRun& run, const std::string& dir);

// Surface corners of every rod edge (x +- w/2 d1 +- t/2 d2 at both ends), the point set of the
// sim_fit metric (reference-notes.md §10).
std::vector<Eigen::Vector3d> ribbonSurfaceCorners(const Design& design);

}  // namespace weft
