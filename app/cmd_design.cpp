// `weft design`: stages I-III and flipping from a target and a graph (DESIGN.md §5).
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "commands.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/stage_list.hpp"
#include "weft/file_util.hpp"

namespace weft::app {
namespace {

struct DesignCli {
  DesignOptions opts;
  std::string width, thickness, size, stages = "all", out, features, variableWidth;
  bool flipFirst = false;
  bool singleOrder = false;
  bool resolutionGiven = false;
};

// "--features 12,40,227": crossing ids (range-checked against the graph by runDesign)
class ConsoleProgress : public Progress {
 public:
  // Progress goes to a terminal only: logs and scripts get just the result line.
  void report(const std::string& phase, double fraction, const std::string& message) override {
    if (!m_tty) return;
    if (fraction >= 0)
      std::fprintf(stderr, "[%s] %3.0f%% %s\n", phase.c_str(), 100 * fraction, message.c_str());
    else
      std::fprintf(stderr, "[%s] %s\n", phase.c_str(), message.c_str());
  }

 private:
  bool m_tty = ::isatty(2) != 0;
};

Progress* g_activeProgress = nullptr;
extern "C" void onInterrupt(int sig) {
  if (g_activeProgress) g_activeProgress->cancel();  // async-signal-safe: an atomic store
  // a second Ctrl-C ends the process at once (the last stage checkpoint is already on disk)
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigaction(sig, &dfl, nullptr);
}

int runDesignCommand(DesignCli& c) {
  LengthArg w = parseLength("--width", c.width), t = parseLength("--thickness", c.thickness),
            s = parseLength("--size", c.size);
  if (s.given && !s.physical) throw InputError("--size: give a physical size with a unit, e.g. 250mm");
  if (w.given) (w.physical ? c.opts.widthMm : c.opts.width) = w.value;
  if (t.given) (t.physical ? c.opts.thicknessMm : c.opts.thickness) = t.value;
  if (s.given) c.opts.sizeMm = s.value;
  if (!c.variableWidth.empty()) {
    // "LO,HI": density-based widths between LO and HI times the width (models.json width_scale_range)
    const size_t comma = c.variableWidth.find(',');
    double lo = 0, hi = 0;
    try {
      if (comma == std::string::npos) throw std::invalid_argument("no comma");
      size_t n1 = 0, n2 = 0;
      lo = std::stod(c.variableWidth.substr(0, comma), &n1);
      hi = std::stod(c.variableWidth.substr(comma + 1), &n2);
      if (n1 != comma || n2 != c.variableWidth.size() - comma - 1) throw std::invalid_argument("trailing text");
    } catch (const std::exception&) {
      throw InputError("--variable-width: expected LO,HI (e.g. 0.5,1.5), got '" + c.variableWidth + "'");
    }
    if (!(lo > 0) || !(hi >= lo) || !std::isfinite(hi))
      throw InputError("--variable-width: need 0 < LO <= HI, got '" + c.variableWidth + "'");
    c.opts.variableWidth = true;
    c.opts.widthScale[0] = lo;
    c.opts.widthScale[1] = hi;
  }
  // thickness in mm without a width or size in mm: converted with the default size-derived scale
  c.opts.stages = parseStageList(c.stages, "--stages");
  c.opts.featureCrossings = parseCrossingIds(c.features, "--features");
  for (auto [name, v] : {std::pair<const char*, double>{"--stage1-rest-length-weight", c.opts.stage1RestLengthWeight},
                         {"--stage1-smoothing-weight", c.opts.stage1SmoothingWeight}})
    if (!(v >= 0) || !std::isfinite(v)) throw InputError(std::string(name) + ": must be a finite number >= 0");
  if (!(c.opts.stage2Tolerance >= 0) || !(c.opts.stage2Tolerance < 1))
    throw InputError("--stage2-tolerance: must be a number in [0, 1) (0 = automatic)");
  if (!(c.opts.featureMultiplier > 0) || !std::isfinite(c.opts.featureMultiplier))
    throw InputError("--feature-weight: must be a positive number");
  c.opts.stage3BeforeFlip = !c.flipFirst;
  c.opts.bothOrders = !c.flipFirst && !c.singleOrder;
  // --init without --resolution or --accuracy keeps that design's resolution (a morph sequence
  // stays at one resolution); otherwise the resolution comes from the accuracy
  if (!c.resolutionGiven && c.opts.accuracy == 0 && !c.opts.initDesign.empty() && !c.opts.resume)
    c.opts.resolution = loadDesign(c.opts.initDesign).resolution;
  else if (!c.resolutionGiven && c.opts.accuracy == 0) c.opts.accuracy = kDefaultAccuracy;
  ensureOutputDir(c.out);
  c.opts.checkpointPath = c.out + "/checkpoint.json";
  ConsoleProgress progress;
  g_activeProgress = &progress;
  struct sigaction sa {};
  sa.sa_handler = onInterrupt;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  DesignRun run;
  try {
    run = runDesign(c.opts, &progress);
  } catch (const Cancelled&) {
    if (::access(c.opts.checkpointPath.c_str(), F_OK) == 0)
      std::fprintf(stderr, "weft: interrupted; the last finished stage (or stage-II phase) is saved in %s "
                           "(continue with the same command and --resume)\n", c.opts.checkpointPath.c_str());
    else
      std::fprintf(stderr, "weft: interrupted before the first stage finished; no checkpoint in %s "
                           "(--resume starts over)\n", c.out.c_str());
    return 130;
  }
  g_activeProgress = nullptr;
  writeDesignOutputs(run, c.out);
  std::printf("design: %zu ribbons, %zu crossings, sim_fit %.4f, %.1f s -> %s/design.json\n",
              run.design.ribbons.size(), run.design.crossings.size(), run.design.metrics["sim_fit"],
              run.totalSeconds, c.out.c_str());
  return 0;
}

}  // namespace

void addDesignCommand(CLI::App& app, CommandRunner& run) {
  auto c = std::make_shared<DesignCli>();
  auto* sub = app.add_subcommand("design", "Inverse design: ribbon rest shapes whose woven equilibrium fits the target");
  sub->add_option("--target", c->opts.targetPath, "Target surface (OBJ triangle mesh)")->required();
  sub->add_option("--graph", c->opts.graphPath, "Weaving topology graph (OBJ v/l)")->required();
  sub->add_option("--out", c->out, "Output folder (design.json, report.json, convergence.csv, weave.obj)")->required();
  auto* resOpt = sub->add_option("--resolution", c->opts.resolution, "Rod edges per segment (>= 5); default: chosen by --accuracy");
  sub->add_option("--accuracy", c->opts.accuracy,
                  "Choose the resolution instead: the lowest (5..40) whose predicted discretisation error (chord sag + width corners vs geodesic torsion) is at most "
                  "this fraction of the bounding-box diagonal (the unit of sim_fit); default 5e-4")
      ->excludes(resOpt);
  sub->add_option("--width", c->width, "Ribbon width: model units (0.118) or physical (12mm); default a third of the median graph edge");
  sub->add_option("--thickness", c->thickness, "Ribbon thickness: model units or physical (0.8mm); default 0.07 x width");
  sub->add_option("--variable-width", c->variableWidth,
                  "LO,HI: widths by crossing density between LO and HI x --width (the paper's variable width, "
                  "models.json width_scale_range, e.g. 0.5,1.5 for the Klein bottle); default constant width");
  sub->add_option("--size", c->size, "Physical size of the target's largest extent (e.g. 250mm); default from --width in mm, else 250mm");
  sub->add_option("--stages", c->stages, "Stages to run: comma list of 1,2,3,flip, or all (= 1,2,3,flip, in that order), or none (topology design only)")->capture_default_str();
  sub->add_option("--threads", c->opts.threads, "Worker threads (0 = all cores)")->capture_default_str();
  sub->add_option("--init", c->opts.initDesign, "Warm-start from an earlier design.json on the same graph (e.g. a morph sequence); a design of another "
                  "resolution is transferred to this one and its equilibrium re-solved (with --stages none: check a "
                  "coarse design in a finer simulation); without --resolution/--accuracy the design's resolution is kept");
  sub->add_flag("--resume", c->opts.resume, "Continue from OUT/checkpoint.json, skipping the stages (and stage-II phases) it finished");
  sub->add_option("--features", c->features,
                  "Feature crossings (the paper's feature spheres): comma list of crossing ids pulled --feature-weight "
                  "times harder to their graph nodes than the others");
  sub->add_option("--feature-weight", c->opts.featureMultiplier, "Weight multiplier of the --features crossings")
      ->capture_default_str();
  sub->add_flag("--fix-boundary", c->opts.fixBoundary, "Pin the positions of boundary crossings (valence < 4)");
  sub->add_option("--optimizer", c->opts.optimizer,
                  "Stage-II optimiser: lbfgs or gauss-newton (trust-region Newton-CG on the Gauss-Newton Hessian)")
      ->capture_default_str();
  sub->add_option("--stage3-method", c->opts.stage3Method,
                  "Stage III: constrained (minimise the stage-II objective subject to no interior crossing "
                  "separating; augmented Lagrangian, Gauss-Newton) or penalty (the authors' objective + contact term)")
      ->capture_default_str();
  sub->add_option("--stage3-margin", c->opts.stage3Margin,
                  "Stage III constrained: every interior separation force must end below -margin x |eps| "
                  "(eps the 75th percentile of the separation forces)")
      ->capture_default_str();
  sub->add_option("--stage3-initial-penalty", c->opts.stage3InitialPenalty,
                  "Stage III constrained: the first penalty of the augmented Lagrangian as a multiple of J")
      ->capture_default_str();
  sub->add_option("--stage3-optimizer", c->opts.stage3Optimizer,
                  "Stage-III penalty method's optimiser: lbfgs or gauss-newton (its Hessian model has the normal "
                  "contact terms, not the tangential ones)")
      ->capture_default_str();
  sub->add_option("--stage1-rest-length-weight", c->opts.stage1RestLengthWeight,
                  "Stage I: weight of the regularisation towards the initial rest lengths")
      ->capture_default_str();
  sub->add_option("--stage1-smoothing-weight", c->opts.stage1SmoothingWeight,
                  "Stage I: weight of the rest-curvature smoothness along each ribbon")
      ->capture_default_str();
  sub->add_option("--initial-design", c->opts.initialDesign, "Stage-I start: surface (projected, geodesic curvature) or straight")->capture_default_str();
  sub->add_option("--time-budget", c->opts.timeBudgetSeconds, "Time budget in seconds of stage II and, separately, of stage III (0 = none)");
  sub->add_option("--max-flips", c->opts.maxFlips, "Flipping: accepted over/under flips at most")->capture_default_str();
  sub->add_option("--refine-rounds", c->opts.refineRounds,
                  "Fit refinement after the last stage (with stage 2): rounds of the stage-II objective with its centreline samples "
                  "reweighted towards the worst ribbon corners, each kept only if sim_fit drops and no crossing separates anew; 0 = off")
      ->capture_default_str();
  sub->add_option("--refine-evaluations", c->opts.refineEvaluations, "Fit refinement: design evaluations per round")
      ->capture_default_str();
  sub->add_flag("--refine-accumulate", c->opts.refineAccumulate,
                "Fit refinement: each round's weights times the last kept round's (renormalised; Lawson's algorithm)");
  sub->add_option("--refine-exponent", c->opts.refineExponent,
                  "Fit refinement: sample weights ~ (corner distance / largest)^exponent, mean 1")
      ->capture_default_str();
  sub->add_flag("--single-order", c->singleOrder,
                "Run stage III then flipping only (default: when stage III has crossings to close, also flipping "
                "then stage III from the same stage-II state, keeping the lower sim_fit)");
  sub->add_option("--stage2-tolerance", c->opts.stage2Tolerance,
                  "Stage II stops after 3 accepted steps each lowering J by less than this fraction; default 1e-5 with a resolution from --accuracy, 1e-6 with --resolution");
  sub->add_flag("--flip-before-stage3", c->flipFirst, "Run the flipping stage before stage III (default: stage III first)");
  sub->callback([c, &run, resOpt] {
    c->resolutionGiven = resOpt->count() > 0;
    run = [c] { return runDesignCommand(*c); };
  });
}

}  // namespace weft::app
