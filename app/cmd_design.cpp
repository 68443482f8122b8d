// `weft design`: stages I-III and flipping from a target and a graph (DESIGN.md §5).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "commands.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/stage_list.hpp"
#include "weft/mesh_io.hpp"
#include "weft/surface_query.hpp"
#include "weft/file_util.hpp"

namespace weft::app {
namespace {

struct DesignCli {
  DesignOptions opts;
  std::string width, thickness, size, stages = "all", out, features, variableWidth;
  bool flipFirst = false;
  bool singleOrder = false;
  bool resolutionGiven = false;
  bool accuracyGiven = false;
  bool allowFarGraph = false;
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

std::string formatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// --resume continues only the run the checkpoint was made by: the same target and graph (by
// content hash) and the options that define the problem; a checkpoint of an unknown stage is
// refused. Otherwise exit 2 naming both sides.
void verifyCheckpoint(const DesignOptions& o) {
  std::error_code ec;
  if (!std::filesystem::exists(o.checkpointPath, ec)) return;  // nothing to resume: starts over
  const Design cp = loadDesign(o.checkpointPath);
  static const std::set<std::string> stages = {"stage1", "stage2", "stage3", "flip", "refine"};
  if (!stages.count(cp.stage))
    throw InputError(o.checkpointPath, 0, "unknown stage '" + cp.stage + "' (expected stage1, stage2, stage3, flip or refine)");
  auto compareHash = [&](const std::string& what, const std::string& path, const std::string& recordedPath,
                         const std::string& recorded) {
    const std::string now = hashFile(path);
    if (!recorded.empty() && now != recorded)
      throw InputError(o.checkpointPath, 0,
                       "--resume: the checkpoint was made from the " + what + " " + recordedPath + " (hash " + recorded +
                           "), this run gives " + path + " (hash " + now + "); rerun without --resume to start over");
  };
  compareHash("target", o.targetPath, cp.inputs.target, cp.inputs.targetHash);
  compareHash("graph", o.graphPath, cp.inputs.graph, cp.inputs.graphHash);
  const nlohmann::json now = designOptionsJson(o);
  const nlohmann::json& was = cp.parameters;
  if (!was.is_object()) return;
  static const std::vector<std::pair<const char*, const char*>> keys = {
      {"width", "--width"}, {"width_mm", "--width"}, {"thickness", "--thickness"}, {"thickness_mm", "--thickness"},
      {"size_mm", "--size"}, {"accuracy", "--accuracy"}, {"variable_width", "--variable-width"},
      {"width_scale", "--variable-width"}, {"fix_boundary", "--fix-boundary"}, {"feature_crossings", "--features"},
      {"feature_multiplier", "--feature-weight"}, {"initial_design", "--initial-design"},
      {"young_modulus", "Young's modulus"}, {"poisson", "Poisson's ratio"}};
  for (const auto& [key, flag] : keys) {
    if (!was.contains(key) || !now.contains(key)) continue;
    const nlohmann::json& w = was[key];
    if (w != now[key])
      throw InputError(o.checkpointPath, 0,
                       std::string("--resume: the checkpoint was made with ") + flag + " " + w.dump() + ", this run has " +
                           now[key].dump() + "; rerun with the same options or without --resume");
  }
  if (o.accuracy == 0 && was.value("accuracy", 0.0) == 0 && was.contains("resolution") && was["resolution"] != o.resolution)
    throw InputError(o.checkpointPath, 0,
                     "--resume: the checkpoint was made with --resolution " + was["resolution"].dump() + ", this run has " +
                         std::to_string(o.resolution) + "; rerun with the same options or without --resume");
}

// A graph for another surface, or in other units, runs to a meaningless design: refused (with the
// measured numbers) when its nodes lie farther than 3 median edges from the target or its
// bounding box differs from the target's by more than 20 % (--allow-far-graph runs anyway).
//
// The ribbon width must fit the graph: wider than the median edge (the distance between
// neighbouring crossings), neighbouring crossings overlap and the equilibrium has no meaning
// (--width 1000 on the unit sphere ended in "internal error: crossingForces: source frames did
// not update"); a thickness above the width is no ribbon.
void checkInputs(const DesignOptions& o, bool allowFar) {
  const TriangleMesh target = readSurfaceObj(o.targetPath);
  WeaveGraph graph = readGraphObj(o.graphPath);
  std::vector<double> lengths;
  for (const auto& e : graph.edges) lengths.push_back((graph.nodes[e[0]] - graph.nodes[e[1]]).norm());
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  const double spacing = lengths[lengths.size() / 2];
  {  // the width and thickness as runDesign resolves them
    const Eigen::Vector3d extent = (target.V.colwise().maxCoeff() - target.V.colwise().minCoeff()).transpose();
    double width = o.width > 0 ? o.width : spacing / 3.0;
    double mmPerUnit = o.sizeMm > 0 ? o.sizeMm / extent.maxCoeff() : o.widthMm > 0 ? o.widthMm / width : 250.0 / extent.maxCoeff();
    if (o.widthMm > 0 && o.width <= 0) width = o.widthMm / mmPerUnit;
    const double widest = width * (o.variableWidth ? std::max({1.0, o.widthScale[0], o.widthScale[1]}) : 1.0);
    const double thickness = o.thickness > 0 ? o.thickness : (o.thicknessMm > 0 ? o.thicknessMm / mmPerUnit : 0.07 * width);
    if (widest > spacing)
      throw InputError("--width: ribbons " + formatNumber(widest) + " model units wide" +
                       (o.widthMm > 0 ? " (" + formatNumber(widest * mmPerUnit) + " mm)" : std::string()) +
                       " are wider than the graph's median edge " + formatNumber(spacing) + " (" + o.graphPath +
                       "): neighbouring crossings would overlap; the default is a third of it");
    if (thickness > width)
      throw InputError("--thickness: " + formatNumber(thickness) + " model units is more than the ribbon width " +
                       formatNumber(width) + " (a ribbon is thin: the default is 0.07 x the width)");
  }
  if (allowFar) return;
  const SurfaceQuery query(target);
  double far = 0;
  int farNode = 0;
  const std::vector<ClosestPoint> cps = query.closest(graph.nodes, o.threads);
  for (size_t i = 0; i < cps.size(); ++i)
    if (std::sqrt(cps[i].squaredDistance) > far) far = std::sqrt(cps[i].squaredDistance), farNode = (int)i;
  const auto flag = " (a graph for another surface or in other units? --allow-far-graph runs it anyway)";
  if (far > 3 * spacing)
    throw InputError(o.graphPath, 0,
                     "node " + std::to_string(farNode + 1) + " lies " + formatNumber(far) + " from the target " +
                         o.targetPath + ", " + formatNumber(far / spacing) + " median edge lengths (" + formatNumber(spacing) +
                         "); at most 3 expected" + flag);
  Eigen::MatrixX3d P((Eigen::Index)graph.nodes.size(), 3);
  for (size_t i = 0; i < graph.nodes.size(); ++i) P.row((Eigen::Index)i) = graph.nodes[i].transpose();
  const double dg = boundingBoxDiagonal(P), dt = boundingBoxDiagonal(target.V);
  if (std::fabs(dg / dt - 1) > 0.2)
    throw InputError(o.graphPath, 0,
                     "the graph's bounding-box diagonal " + formatNumber(dg) + " is " + formatNumber(100 * dg / dt) +
                         " % of the target's (" + formatNumber(dt) + ", " + o.targetPath + "); 80-120 % expected" + flag);
}

// design.json the same for the same problem (DESIGN.md: reproducible): the wall and CPU times
// and the thread count of the run go to report.json only.
DesignRun deterministicDesign(const DesignRun& run) {
  DesignRun out = run;
  stripRunTimings(out.design);
  return out;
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
  if (c.accuracyGiven && !(c.opts.accuracy > 0 && c.opts.accuracy < 1))
    throw InputError("--accuracy: must be a fraction of the bounding-box diagonal between 0 and 1 (e.g. 5e-4), got " +
                     formatNumber(c.opts.accuracy));
  // --init without --resolution or --accuracy keeps that design's resolution (a morph sequence
  // stays at one resolution); otherwise the resolution comes from the accuracy
  if (!c.resolutionGiven && c.opts.accuracy == 0 && !c.opts.initDesign.empty() && !c.opts.resume)
    c.opts.resolution = loadDesign(c.opts.initDesign).resolution;
  else if (!c.resolutionGiven && c.opts.accuracy == 0) c.opts.accuracy = kDefaultAccuracy;
  requireInputFile(c.opts.targetPath);
  requireInputFile(c.opts.graphPath);
  if (!c.opts.initDesign.empty()) requireInputFile(c.opts.initDesign);
  for (const char* name : {"design.json", "report.json", "convergence.csv", "weave.obj", "checkpoint.json"})
    refuseToReplaceInput(c.out + "/" + name, {c.opts.targetPath, c.opts.graphPath, c.opts.initDesign}, "--out");
  checkInputs(c.opts, c.allowFarGraph);
  ensureOutputDir(c.out);
  OutputDirLock lock(c.out);  // one run per folder: a second one would mix its files with ours
  c.opts.checkpointPath = c.out + "/checkpoint.json";
  if (c.opts.resume) verifyCheckpoint(c.opts);
  // a run that fails keeps the checkpoint it found (an interrupted one keeps its own for --resume)
  FileRestorer checkpointGuard(c.opts.checkpointPath);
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
    checkpointGuard.keep();
    if (::access(c.opts.checkpointPath.c_str(), F_OK) == 0)
      std::fprintf(stderr, "weft: interrupted; the last finished stage (or stage-II phase) is saved in %s "
                           "(continue with the same command and --resume)\n", c.opts.checkpointPath.c_str());
    else
      std::fprintf(stderr, "weft: interrupted before the first stage finished; no checkpoint in %s "
                           "(--resume starts over)\n", c.out.c_str());
    return 130;
  }
  g_activeProgress = nullptr;
  const DesignRun out = deterministicDesign(run);
  requireFiniteJson(designReportJson(out), c.out + "/report.json");  // and design.json: designJsonText
  writeDesignOutputs(out, c.out);
  checkpointGuard.keep();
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
  auto* accOpt = sub->add_option("--accuracy", c->opts.accuracy,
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
  sub->add_flag("--allow-far-graph", c->allowFarGraph,
                "Run although the graph's nodes lie far from the target or its extent differs from the target's by "
                "more than 20 % (a deliberate partial graph)");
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
  sub->callback([c, &run, resOpt, accOpt] {
    c->resolutionGiven = resOpt->count() > 0;
    c->accuracyGiven = accOpt->count() > 0;
    run = [c] { return runDesignCommand(*c); };
  });
}

}  // namespace weft::app
