// `weft inspect`: validate a target and a graph, trace the ribbons and count everything.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/graph/graph_stats.hpp"
#include "weft/mesh_io.hpp"
#include "weft/resolution.hpp"
#include "weft/ribbon_network.hpp"

namespace weft::app {

namespace {
struct InspectOptions {
  std::string target, graph, json;
  int resolution = 20;
};

int runInspect(const InspectOptions& o) {
  if (o.resolution < 5) throw InputError("--resolution: must be at least 5 edges per segment");
  if (!o.json.empty()) refuseToReplaceInput(o.json, {o.target, o.graph}, "--json");
  TriangleMesh surface = readSurfaceObj(o.target);
  WeaveGraph graph = readGraphObj(o.graph);
  RibbonNetwork net = RibbonNetwork::build(graph, o.graph);
  RibbonNetworkStats st = net.stats(o.resolution);
  double diag = boundingBoxDiagonal(surface.V);

  nlohmann::json j;
  j["schema"] = "weft.inspect/1";
  j["target"] = o.target;
  j["graph"] = o.graph;
  j["resolution"] = o.resolution;
  j["crossings"] = st.crossings;
  j["ribbons"] = st.ribbons;
  j["closed_ribbons"] = st.closedRibbons;
  j["open_ribbons"] = st.openRibbons;
  j["segments"] = st.segments;
  j["graph_nodes"] = graph.nodes.size();
  j["valence_histogram"] = {{"1", st.valenceHistogram[1]}, {"2", st.valenceHistogram[2]},
                            {"3", st.valenceHistogram[3]}, {"4", st.valenceHistogram[4]}};
  j["sim_dofs"] = st.simDofs;
  j["design_dofs"] = st.designDofs;
  j["target_vertices"] = surface.V.rows();
  j["target_triangles"] = surface.F.rows();
  j["bbox_diagonal"] = diag;
  j["median_edge_length"] = net.medianEdgeLength();
  nlohmann::json conflicts = nlohmann::json::array();
  for (auto& c : net.conflicts())
    conflicts.push_back({{"crossing0", c.crossing0}, {"crossing1", c.crossing1}, {"segment", c.segment}});
  j["over_under_conflicts"] = conflicts;
  // the error model of weft/resolution.hpp at weft design's default width (a third of the median
  // graph edge)
  const PredictedError pe = predictDiscretisationError(net, o.resolution, net.medianEdgeLength() / 3.0);
  j["discretisation_error"] = pe.total();
  j["discretisation_sag"] = pe.sag;
  j["discretisation_twist"] = pe.twist;

  // the weaver's statistics (pattern detected from the faces), as `weft graph` prints them
  const WeaveGraphStats ws = computeWeaveGraphStats(net);
  j["weave_stats"] = weaveGraphStatsJson(ws);

  std::printf("target    %s: %lld vertices, %lld triangles, bbox diagonal %.6g\n", o.target.c_str(),
              (long long)surface.V.rows(), (long long)surface.F.rows(), diag);
  std::printf("graph     %s: %zu nodes, %zu edges\n", o.graph.c_str(), graph.nodes.size(), graph.edges.size());
  std::printf("valence   1: %d  2: %d  3: %d  4: %d\n", st.valenceHistogram[1], st.valenceHistogram[2],
              st.valenceHistogram[3], st.valenceHistogram[4]);
  std::printf("crossings %d\nribbons   %d (%d closed, %d open)\nsegments  %d\n", st.crossings, st.ribbons,
              st.closedRibbons, st.openRibbons, st.segments);
  std::printf("dofs      sim %lld, design %lld at resolution %d\n", st.simDofs, st.designDofs, o.resolution);
  std::printf("error     %.2e of the diagonal at resolution %d: sag %.2e (rod chords vs the ribbons' curvature) + "
              "twist %.2e (the default width's corners vs the surface's geodesic torsion); weft design "
              "--accuracy picks the resolution from it\n", pe.total(), o.resolution, pe.sag, pe.twist);
  if (net.conflicts().empty()) {
    std::printf("over/under alternates at every crossing\n");
  } else {
    std::printf("over/under conflicts: %zu (crossing pairs that cannot alternate):", net.conflicts().size());
    for (size_t k = 0; k < net.conflicts().size() && k < 20; ++k)
      std::printf(" %d-%d", net.conflicts()[k].crossing0, net.conflicts()[k].crossing1);
    std::printf("%s\n", net.conflicts().size() > 20 ? " ..." : "");
  }
  std::printf("weave     %s", weaveGraphStatsSummary(ws).c_str());
  if (!o.json.empty()) writeFileAtomically(o.json, j.dump(1) + "\n");
  return 0;
}
}  // namespace

void addInspectCommand(CLI::App& app, CommandRunner& run) {
  auto opts = std::make_shared<InspectOptions>();
  auto* sub = app.add_subcommand("inspect", "Validate a target and a graph, trace ribbons, count crossings and DoFs");
  sub->add_option("--target", opts->target, "Target surface (OBJ triangle mesh)")->required();
  sub->add_option("--graph", opts->graph, "Weaving topology graph (OBJ v/l)")->required();
  sub->add_option("--resolution", opts->resolution, "Rod edges per segment (>= 5)")->capture_default_str();
  sub->add_option("--json", opts->json, "Also write the statistics as JSON to this file");
  sub->callback([opts, &run] { run = [opts] { return runInspect(*opts); }; });
}

}  // namespace weft::app
