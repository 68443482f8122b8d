// `weft demo`: the newcomer's first run. Built-in target (no input files) -> automatic triaxial
// graph -> design -> cut plan -> render -> weaving guide, all under --out. It runs every stage of
// the pipeline this build has and says where its files are.
#include <chrono>
#include <cmath>
#include <set>
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "demo_steps.hpp"
#include "weft/auto_graph.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/ribbon_network.hpp"

namespace weft::app {
namespace {

struct DemoOptions {
  std::string out = "weft-demo";
  std::string target = "ellipsoid";
  std::string pattern = "triaxial";
  double spacing = 0.5;
  int resolution = 10;
  std::string stages = "all";
  int threads = 0;
  std::string graphMethod = "structured";
};

// Scales a point on the unit sphere onto the built-in target's surface.
Eigen::Vector3d onBuiltin(const std::string& target, const Eigen::Vector3d& unit) {
  if (target == "ellipsoid") return Eigen::Vector3d(1.0 * unit.x(), 0.8 * unit.y(), 0.65 * unit.z());
  return unit;
}

WeaveGraph structuredGraphOnBuiltin(const std::string& target) {
  TriangleMesh base = makeIcosphere(1);
  PolygonMesh pm;
  pm.V = base.V;
  for (Eigen::Index f = 0; f < base.F.rows(); ++f) pm.faces.push_back({base.F(f, 0), base.F(f, 1), base.F(f, 2)});
  WeaveGraph g = medialGraph(pm);
  for (auto& p : g.nodes) p = onBuiltin(target, p.normalized());
  validateAndMergeGraph(g, "built-in graph");
  return g;
}

double seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

int runDemo(const DemoOptions& o) {
  const double t0 = seconds();
  // Check every option before anything is written (bad input leaves no files behind).
  if (o.resolution < 5) throw InputError("--resolution: must be at least 5 edges per segment");
  if (o.graphMethod != "structured" && o.graphMethod != "remesh")
    throw InputError("--graph-method: expected structured or remesh, got '" + o.graphMethod + "'");
  if (o.graphMethod == "remesh") {
    (void)parseWeavePattern(o.pattern);
    if (!(o.spacing > 0) || !std::isfinite(o.spacing)) throw InputError("--spacing: must be a positive length");
  }
  if (o.threads < 0) throw InputError("--threads: must be 0 (all cores) or more");
  const std::set<std::string> stages = availableDesignStages(o.stages);
  TriangleMesh target = makeBuiltinTarget(o.target);
  ensureOutputDir(o.out);
  std::string dir = std::filesystem::absolute(o.out).string();
  std::printf("weft demo -> %s\n", dir.c_str());

  std::string targetPath = dir + "/target.obj";
  writeSurfaceObj(target, targetPath);
  std::printf("  target   built-in '%s': %lld triangles -> target.obj\n", o.target.c_str(), (long long)target.F.rows());

  std::string graphPath = dir + "/graph.obj";
  if (o.graphMethod == "structured") {
    // The medial graph of the target's own coarse icosahedral mesh: a kagome weave with the 12
    // pentagonal singularities placed symmetrically, whose ribbons close into short loops.
    WeaveGraph g = structuredGraphOnBuiltin(o.target);
    RibbonNetwork net = RibbonNetwork::build(g, "built-in graph");
    writeGraphObj(g, graphPath);
    std::printf("  graph    structured triaxial (icosahedral medial graph): %zu crossings, %zu ribbons -> graph.obj\n",
                net.crossings().size(), net.ribbons().size());
  } else {
    AutoGraphOptions go;
    go.pattern = parseWeavePattern(o.pattern);
    go.spacing = o.spacing;
    go.sourceName = "built-in " + o.target;
    AutoGraphResult g = generateWeaveGraph(target, go);
    writeGraphObj(g.graph, graphPath);
    std::printf("  graph    %s, spacing %.3g: %d crossings, %d ribbons, %d singularities -> graph.obj\n",
                o.pattern.c_str(), o.spacing, g.stats.crossings, g.stats.ribbons, g.stats.singularities);
  }

  DesignOptions dopt;
  dopt.targetPath = targetPath;
  dopt.graphPath = graphPath;
  dopt.resolution = o.resolution;
  dopt.threads = o.threads;
  dopt.stages = stages;
  DesignRun run = runDesign(dopt, nullptr);
  std::string designDir = dir + "/design";
  writeDesignOutputs(run, designDir);
  std::printf("  design   stages [%s]: sim_fit %.4f in %.1f s -> design/design.json, report.json, weave.obj\n",
              describeStages(dopt.stages).c_str(), run.design.metrics["sim_fit"], run.totalSeconds);

  runDemoDownstream(designDir + "/design.json", dir);
  std::printf("done in %.1f s. Open %s/ to see the files.\n", seconds() - t0, dir.c_str());
  return 0;
}

}  // namespace

void addDemoCommand(CLI::App& app, CommandRunner& run) {
  auto o = std::make_shared<DemoOptions>();
  auto* sub = app.add_subcommand("demo", "Run the whole pipeline on a built-in target (no input files needed)");
  sub->add_option("--out", o->out, "Output folder")->capture_default_str();
  sub->add_option("--target", o->target, "Built-in target: ellipsoid or sphere")->capture_default_str();
  sub->add_option("--pattern", o->pattern, "Weave pattern: triaxial or biaxial")->capture_default_str();
  sub->add_option("--graph-method", o->graphMethod, "structured (icosahedral medial graph) or remesh (weft graph's method)")->capture_default_str();
  sub->add_option("--spacing", o->spacing, "Remeshing edge length for --graph-method remesh (model units)")->capture_default_str();
  sub->add_option("--resolution", o->resolution, "Rod edges per segment (>= 5)")->capture_default_str();
  sub->add_option("--stages", o->stages, "Design stages to run (1,2,3,flip, all, none)")->capture_default_str();
  sub->add_option("--threads", o->threads, "Worker threads (0 = all cores)")->capture_default_str();
  sub->callback([o, &run] { run = [o] { return runDemo(*o); }; });
}

}  // namespace weft::app
