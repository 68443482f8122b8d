// `weft graph`: automatic weaving topology graph on a target surface (weft/auto_graph.hpp).
//   weft graph --target S.obj --pattern triaxial|biaxial --spacing L|--crossings N --out G.obj
//              [--size 250mm] [--method field|isotropic (default field)] [--align none|curvature|boundary|direction
//              [--align-weight W] [--direction X,Y,Z]] [--singularities FILE] [--json STATS.json]
// L is the remeshed triangle edge length in model units (graph edges come out at ~L/2), or a
// physical length ("30mm", "3cm", "0.03m") when --size gives the physical size of the target's
// largest bounding-box extent. Bad flags and inputs: one line, exit 2, nothing written.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.hpp"
#include "weft/auto_graph.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/graph/direction_field.hpp"
#include "weft/graph/graph_stats.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"

namespace weft::app {
namespace {

struct GraphCommandOptions {
  std::string target, pattern = "triaxial", spacing, size, out;
  std::string method = "field", align = "none", direction, singularities, json;
  double alignWeight = 1.0;
  long crossings = 0;
  int iterations = 6;
  int relax = 40;
};

// Parses "12", "12mm", "1.2cm", "0.012m". Returns the number; `unitMm` = mm per unit (0 = bare).
double parseLength(const std::string& flag, const std::string& text, double& unitMm) {
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    throw InputError(flag + ": expected a length such as 0.2 or 30mm, got '" + text + "'");
  }
  std::string unit = text.substr(used);
  if (unit.empty()) unitMm = 0;
  else if (unit == "mm") unitMm = 1;
  else if (unit == "cm") unitMm = 10;
  else if (unit == "m") unitMm = 1000;
  else if (unit == "in") unitMm = 25.4;
  else throw InputError(flag + ": unknown unit '" + unit + "' in '" + text + "' (use mm, cm, m or in)");
  if (!std::isfinite(value) || !(value > 0))
    throw InputError(flag + ": must be a positive length, got '" + text + "'");
  return value;
}

// Parses "X,Y,Z" (a non-zero direction).
Eigen::Vector3d parseDirection(const std::string& text) {
  Eigen::Vector3d d;
  std::string rest = text;
  for (int c = 0; c < 3; ++c) {
    const size_t comma = rest.find(',');
    if ((c < 2) != (comma != std::string::npos))
      throw InputError("--direction: expected X,Y,Z, got '" + text + "'");
    const std::string item = c < 2 ? rest.substr(0, comma) : rest;
    size_t used = 0;
    try {
      d[c] = std::stod(item, &used);
    } catch (const std::exception&) {
      used = std::string::npos;
    }
    if (used != item.size() || !std::isfinite(d[c])) throw InputError("--direction: expected X,Y,Z, got '" + text + "'");
    if (c < 2) rest = rest.substr(comma + 1);
  }
  if (!(d.norm() > 0)) throw InputError("--direction: must not be zero");
  return d.normalized();
}

int runGraph(const GraphCommandOptions& o) {
  AutoGraphOptions opt;
  opt.pattern = parseWeavePattern(o.pattern, "--pattern");
  if (o.iterations < 1 || o.iterations > 100)
    throw InputError("--iterations: must be between 1 and 100, got " + std::to_string(o.iterations));
  if (o.relax < 0 || o.relax > 1000)
    throw InputError("--relax: must be between 0 and 1000, got " + std::to_string(o.relax));
  opt.remeshIterations = o.iterations;
  opt.method = parseGraphMethod(o.method, "--method");
  opt.field.N = opt.pattern == WeavePattern::Biaxial ? 4 : 6;
  opt.field.align = parseFieldAlign(o.align, "--align");
  if (!std::isfinite(o.alignWeight) || o.alignWeight < 0)
    throw InputError("--align-weight: must be a finite number >= 0, got " + std::to_string(o.alignWeight));
  opt.field.alignWeight = o.alignWeight;
  if (!o.direction.empty()) {
    if (opt.field.align != DirectionFieldOptions::Align::Direction)
      throw InputError("--direction: needs --align direction");
    opt.field.direction = parseDirection(o.direction);
  } else if (opt.field.align == DirectionFieldOptions::Align::Direction) {
    throw InputError("--align direction: needs --direction X,Y,Z");
  }
  if (!o.singularities.empty()) {
    requireInputFile(o.singularities);
    opt.field.placed = readPlacedSingularities(o.singularities, opt.field.N);
  }
  if (opt.method == GraphMethod::Isotropic &&
      (opt.field.align != DirectionFieldOptions::Align::None || !opt.field.placed.empty()))
    throw InputError(std::string(opt.field.placed.empty() ? "--align" : "--singularities") +
                     ": applies to --method field only");
  opt.quadRelaxIterations = o.relax;
  double spacingUnit = 0, sizeUnit = 0;
  if (o.spacing.empty() && o.crossings <= 0) throw InputError("--spacing: required (or --crossings N)");
  double spacing = o.crossings > 0 && o.spacing.empty() ? 1.0 : parseLength("--spacing", o.spacing, spacingUnit);
  double size = 0;
  if (!o.size.empty()) {
    size = parseLength("--size", o.size, sizeUnit);
    if (sizeUnit == 0) throw InputError("--size: needs a unit (e.g. 250mm), got '" + o.size + "'");
  }
  if (spacingUnit != 0 && o.size.empty())
    throw InputError("--spacing: a physical length ('" + o.spacing +
                     "') needs --size (the target's largest extent, e.g. --size 250mm)");

  requireInputFile(o.target);
  refuseToReplaceInput(o.out, {o.target}, "--out");
  {  // Fail before the work if the output cannot be written there.
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::path out(o.out), parent = fs::path(o.out).parent_path();
    if (fs::is_directory(out, ec)) throw InputError(o.out, 0, "is a directory, expected an output file name");
    if (!parent.empty() && !fs::is_directory(parent, ec))
      throw InputError(o.out, 0, "the output folder " + parent.string() + " does not exist");
    if (!o.json.empty()) {
      const fs::path jparent = fs::path(o.json).parent_path();
      if (fs::is_directory(fs::path(o.json), ec)) throw InputError(o.json, 0, "is a directory, expected a JSON file name");
      if (!jparent.empty() && !fs::is_directory(jparent, ec))
        throw InputError(o.json, 0, "the output folder " + jparent.string() + " does not exist");
    }
  }
  TriangleMesh target = readSurfaceObj(o.target);
  if (spacingUnit != 0) {
    Eigen::Vector3d extent = target.V.colwise().maxCoeff() - target.V.colwise().minCoeff();
    double mmPerModelUnit = size * sizeUnit / extent.maxCoeff();
    spacing = spacing * spacingUnit / mmPerModelUnit;
  }
  opt.spacing = spacing;
  opt.sourceName = o.target;
  if (o.crossings < 0) throw InputError("--crossings: must be positive, got " + std::to_string(o.crossings));
  opt.targetCrossings = o.crossings;

  AutoGraphResult result;
  try {
    result = generateWeaveGraph(target, opt);
  } catch (const InputError&) {
    // a remeshed non-manifold surface falls apart into pieces: name the cause, not the pieces
    const std::string nm = nonManifoldProblem(target);
    if (!nm.empty()) throw InputError(o.target, 0, nm + "; weft graph needs a manifold surface");
    throw;
  }
  RibbonNetwork net = RibbonNetwork::build(result.graph, o.out);
  RibbonNetworkStats st = net.stats(20);
  writeGraphObj(result.graph, o.out);

  const AutoGraphStats& s = result.stats;
  std::printf("wrote %s: %s graph, %zu nodes, %zu edges, median edge %.4g (spacing %.4g model units)\n",
              o.out.c_str(), weavePatternName(opt.pattern), result.graph.nodes.size(),
              result.graph.edges.size(), s.medianGraphEdge, s.spacing);
  std::printf("crossings %d, ribbons %d (%d closed, %d open), valence 2: %d  3: %d  4: %d, over/under conflicts %d\n",
              st.crossings, st.ribbons, st.closedRibbons, st.openRibbons, st.valenceHistogram[2],
              st.valenceHistogram[3], st.valenceHistogram[4], st.conflicts);
  std::printf("base mesh %d vertices, %d faces (%s), chi %d, %d boundary loop(s), %d singular vertices",
              s.baseVertices, s.baseFaces, opt.pattern == WeavePattern::Biaxial ? "quads" : "triangles",
              s.eulerCharacteristic, s.boundaryLoops, s.singularities);
  if (opt.pattern == WeavePattern::Biaxial) std::printf(", %d unpaired triangles", s.unpairedTriangles);
  if (s.distortedCrossings > 0)
    std::printf("\nwarning: %d crossing(s) have their edges far from the surface plane; a smaller --spacing resolves the surface better",
                s.distortedCrossings);
  std::printf("\ntime %.2f s (remeshing %.2f s", s.seconds, s.remeshSeconds);
  if (opt.method == GraphMethod::FieldAligned)
    std::printf(", field %.2f s on %d vertices, %d run(s); spacing used %.4g", s.fieldSeconds, s.fieldVertices,
                s.spacingRounds, s.spacing);
  std::printf(")\n");
  GraphStatsOptions so;
  so.patternGiven = true;
  so.pattern = opt.pattern;
  so.spacing = s.spacing;
  const WeaveGraphStats ws = computeWeaveGraphStats(net, so);
  std::printf("%s", weaveGraphStatsSummary(ws).c_str());
  if (!o.json.empty()) {
    nlohmann::json j;
    j["schema"] = "weft.graph/1";
    j["target"] = o.target;
    j["graph"] = o.out;
    j["method"] = graphMethodName(opt.method);
    j["spacing"] = s.spacing;
    j["seconds"] = s.seconds;
    j["base_vertices"] = s.baseVertices;
    j["base_faces"] = s.baseFaces;
    j["base_singular_vertices"] = s.singularities;
    j["stats"] = weaveGraphStatsJson(ws);
    writeFileAtomically(o.json, j.dump(1) + "\n");
  }
  return 0;
}

}  // namespace

void addGraphCommand(CLI::App& app, CommandRunner& run) {
  auto o = std::make_shared<GraphCommandOptions>();
  auto* sub = app.add_subcommand("graph", "Generate a weaving topology graph (triaxial or biaxial) on a target surface");
  sub->add_option("--target", o->target, "Target surface (OBJ triangle mesh)")->required();
  sub->add_option("--pattern", o->pattern, "Weave pattern: triaxial (kagome) or biaxial")->capture_default_str();
  sub->add_option("--spacing", o->spacing,
                  "Remeshed triangle edge length L: model units (0.2) or physical with --size (30mm); "
                  "graph edges come out at about L/2");
  sub->add_option("--crossings", o->crossings, "Aim at about this many crossings (instead of --spacing)");
  sub->add_option("--size", o->size, "Physical size of the target's largest bounding-box extent (e.g. 250mm)");
  sub->add_option("--out", o->out, "Output graph (OBJ v/l lines, written atomically)")->required();
  sub->add_option("--method", o->method, "Base mesh: isotropic (CGAL remeshing) or field (aligned to a smooth direction field)")
      ->capture_default_str();
  sub->add_option("--align", o->align, "--method field: align the field to none, curvature, boundary or direction")
      ->capture_default_str();
  sub->add_option("--align-weight", o->alignWeight, "--method field: alignment strength (0 = smoothest field)")
      ->capture_default_str();
  sub->add_option("--direction", o->direction, "--align direction: the direction X,Y,Z (projected on the surface)");
  sub->add_option("--singularities", o->singularities,
                  "--method field: file of placed singularities, one 'x y z valence' per line "
                  "(triaxial 5/7, biaxial 3/5)");
  sub->add_option("--json", o->json, "Also write the graph's statistics (weft/graph/graph_stats.hpp) as JSON");
  sub->add_option("--iterations", o->iterations, "Isotropic remeshing iterations (1-100)")->capture_default_str();
  sub->add_option("--relax", o->relax, "Biaxial: square-relaxation sweeps of the quad mesh (0-1000)")
      ->capture_default_str();
  sub->callback([o, &run] { run = [o] { return runGraph(*o); }; });
}

}  // namespace weft::app
