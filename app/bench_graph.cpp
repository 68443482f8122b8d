// `weft bench graph`: the designer graph of every reference model beside the automatic graphs
// (weft/auto_graph.hpp, one per --graph-methods entry) at the spacing whose crossing count is
// within 5 % of the designer graph's, all measured by weft/graph/graph_stats.hpp. The pattern is
// the designer graph's (detected from its faces: triaxial, biaxial for bob_quad_1). The spacing is
// searched by secant steps on log(crossings) vs log(spacing) (crossings ~ area / spacing^2), at
// most 10 generations. With --design, `weft design` with its default settings runs on the
// designer graph and on each automatic graph: sim_fit, separating crossings, seconds.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "bench_suites.hpp"
#include "weft/auto_graph.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/graph/graph_stats.hpp"
#include "weft/mesh_io.hpp"
#include "weft/resolution.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/timing.hpp"

namespace weft::app {
namespace {
using nlohmann::json;

double surfaceArea(const TriangleMesh& m) {
  double a = 0;
  for (int f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d p0 = m.V.row(m.F(f, 0)), p1 = m.V.row(m.F(f, 1)), p2 = m.V.row(m.F(f, 2));
    a += 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

struct AutoAttempt {
  double spacing = 0;
  AutoGraphResult result;
  int crossings = 0;
};

// The automatic graph whose crossings are within 5 % of `target` (or the closest of the tries).
json matchCrossings(const TriangleMesh& surface, const std::string& surfacePath, WeavePattern pattern,
                    GraphMethod method, int target, const std::filesystem::path& graphOut, double& seconds,
                    WeaveGraphStats& stats, bool& ok) {
  AutoGraphOptions opt;
  opt.pattern = pattern;
  opt.method = method;
  opt.field.N = pattern == WeavePattern::Biaxial ? 4 : 6;
  opt.sourceName = surfacePath;
  // kagome on triangles of edge L: one crossing per triangle edge, 2 sqrt(3) area / L^2 of them;
  // biaxial: about four times as many at the same L (the quads are split once)
  double L = std::sqrt(2.0 * std::sqrt(3.0) * surfaceArea(surface) / std::max(1, target));
  if (pattern == WeavePattern::Biaxial) L *= 2.0;
  const double maxL = 0.45 * boundingBoxDiagonal(surface.V);  // generateWeaveGraph refuses > 0.5
  std::vector<std::pair<double, int>> tries;  // (spacing, crossings)
  AutoAttempt best;
  bool haveBest = false;
  json triesJson = json::array();
  seconds = 0;
  ok = false;
  for (int it = 0; it < 10; ++it) {
    L = std::min(L, maxL);
    if (!tries.empty() && L == tries.back().first) break;  // clamped twice: no coarser graph
    opt.spacing = L;
    AutoGraphResult r = generateWeaveGraph(surface, opt);
    seconds += r.stats.seconds;
    const int c = r.stats.crossings;
    tries.push_back({L, c});
    triesJson.push_back({{"spacing", L}, {"crossings", c}, {"seconds", r.stats.seconds}});
    if (!haveBest || std::abs(c - target) < std::abs(best.crossings - target)) {
      best.spacing = L;
      best.crossings = c;
      best.result = std::move(r);
      haveBest = true;
    }
    if (std::abs(c - target) <= 0.05 * target) {
      ok = true;
      break;
    }
    // secant on log c = a + b log L (b = -2 until two tries exist)
    double b = -2.0;
    if (tries.size() >= 2) {
      const auto& p = tries[tries.size() - 2];
      const auto& q = tries.back();
      if (p.second > 0 && q.second > 0 && std::abs(std::log(q.first / p.first)) > 1e-9) {
        b = std::log(double(q.second) / p.second) / std::log(q.first / p.first);
        if (!(b < -0.5) || !(b > -5)) b = -2.0;  // crossings jump with the topology; stay sane
      }
    }
    L = L * std::exp(std::log(double(target) / std::max(1, c)) / b);
    L *= 1.0 + 1e-3 * it;  // never retry the identical spacing
  }
  const RibbonNetwork net = RibbonNetwork::build(best.result.graph, surfacePath);
  GraphStatsOptions so;
  so.patternGiven = true;
  so.pattern = pattern;
  so.spacing = best.spacing;
  stats = computeWeaveGraphStats(net, so);
  writeGraphObj(best.result.graph, graphOut.string());
  return {{"spacing", best.spacing}, {"tries", triesJson}, {"within_5_percent", ok},
          {"base_singular_vertices", best.result.stats.singularities}};
}

json designDefaults(const std::string& target, const std::string& graph, int threads) {
  DesignOptions o;  // `weft design` defaults: resolution from the default accuracy
  o.targetPath = target;
  o.graphPath = graph;
  o.accuracy = kDefaultAccuracy;
  o.threads = threads;
  const double cpu0 = processCpuSeconds();
  const DesignRun run = runDesign(o, nullptr);
  const json r = designReportJson(run);
  return {{"sim_fit", r.value("sim_fit", 0.0)},
          {"separating_crossings", r.value("separating_crossings", 0)},
          {"seconds", r.value("total_seconds", 0.0)},
          {"cpu_seconds", processCpuSeconds() - cpu0},
          {"resolution", r.value("resolution", 0)}};
}

std::string holesCell(const WeaveGraphStats& s) {
  std::string out = std::to_string(s.singularHoleCount());
  std::string parts;
  for (const auto& [k, n] : s.singularHolesBySides()) parts += (parts.empty() ? "" : ",") + std::to_string(n) + "x" + std::to_string(k);
  return parts.empty() ? out : out + "(" + parts + ")";
}

void printRow(const std::string& model, const std::string& graph, const WeaveGraphStats& s, double seconds,
              const json& design) {
  char fit[48] = "-";
  if (design.is_object())
    std::snprintf(fit, sizeof fit, "%.4f/%d/%.0fs", design.value("sim_fit", 0.0), design.value("separating_crossings", 0),
                  design.value("seconds", 0.0));
  std::printf("%-24s %-10s %6d %4d/%-4d %6.1f %5d %-22s %6.1f%% %6.1f%% %6.1f %7.2f %s\n", model.c_str(), graph.c_str(),
              s.crossings, s.ribbons, s.closedRibbons, s.crossingsPerRibbonMedian, s.crossingsPerRibbonMax,
              holesCell(s).c_str(), 100 * s.spacingDeviationMedian, 100 * s.spacingDeviationMax, s.angleDeviationMean,
              seconds, fit);
  std::fflush(stdout);
}

}  // namespace

int runGraphBench(const DesignBenchArgs& a) {
  const std::vector<BenchModel> models = selectModels(readModelsJson(a.data), a.data, a.models);
  std::vector<GraphMethod> methods;
  for (const auto& m : splitList(a.graphMethods)) methods.push_back(parseGraphMethod(m, "--graph-methods"));
  if (methods.empty()) throw InputError("--graph-methods: name at least one of isotropic, field");
  namespace fs = std::filesystem;
  fs::path work = a.out.empty() ? fs::temp_directory_path() / ("weft-bench-graph-" + std::to_string(::getpid()))
                                : fs::path(a.out + ".graphs");
  fs::create_directories(work);
  json out = a.record;
  out["suite"] = "graph";
  out["load_average"] = loadAverage();
  out["design"] = a.graphDesign;
  out["models"] = json::array();
  std::printf("%-24s %-10s %6s %9s %6s %5s %-22s %7s %7s %6s %7s %s\n", "model", "graph", "cross", "rib/closed",
              "c/r med", "max", "singular holes", "sp dev", "sp max", "ang", "gen s",
              a.graphDesign ? "sim_fit/sep/s" : "");
  for (const BenchModel& m : models) {
    const fs::path dir = fs::path(a.data) / m.name;
    const std::string surfacePath = (dir / "surface.obj").string(), graphPath = (dir / "graph.obj").string();
    const TriangleMesh surface = readSurfaceObj(surfacePath);
    const RibbonNetwork designerNet = RibbonNetwork::build(readGraphObj(graphPath), graphPath);
    const WeaveGraphStats designer = computeWeaveGraphStats(designerNet);
    json row;
    row["name"] = m.name;
    row["pattern"] = weavePatternName(designer.pattern);
    row["designer"] = {{"stats", weaveGraphStatsJson(designer)}};
    json designerDesign;
    if (a.graphDesign) {
      designerDesign = designDefaults(surfacePath, graphPath, a.threads);
      row["designer"]["design"] = designerDesign;
    }
    printRow(m.name, "designer", designer, 0.0, designerDesign);
    row["automatic"] = json::array();
    for (GraphMethod method : methods) {
      json entry;
      entry["method"] = graphMethodName(method);
      const fs::path graphOut = work / (m.name + "_" + graphMethodName(method) + ".obj");
      try {
        double seconds = 0;
        WeaveGraphStats s;
        bool ok = false;
        entry["search"] = matchCrossings(surface, surfacePath, designer.pattern, method, designer.crossings, graphOut,
                                         seconds, s, ok);
        entry["graph"] = graphOut.string();
        entry["generation_seconds"] = seconds;
        entry["stats"] = weaveGraphStatsJson(s);
        json design;
        if (a.graphDesign) {
          design = designDefaults(surfacePath, graphOut.string(), a.threads);
          entry["design"] = design;
        }
        printRow("", std::string(graphMethodName(method)) + (ok ? "" : "*"), s, seconds, design);
      } catch (const InputError& e) {
        entry["error"] = e.what();
        std::printf("%-24s %-10s error: %s\n", "", graphMethodName(method), e.what());
      }
      row["automatic"].push_back(entry);
    }
    out["models"].push_back(row);
    if (!a.out.empty()) writeFileAtomically(a.out, out.dump(1) + "\n");  // partial results survive a kill
  }
  std::printf("(c/r = crossings per ribbon; sp dev = median / max |ribbon spacing / reference - 1| (reference: "
              "--spacing for automatic graphs, the median for the designer's); ang = mean deviation of the family "
              "angle from 60 / 90 deg; gen s = seconds of all generations of the spacing search; * = no spacing "
              "within 5 %% of the designer's crossings; load %.1f)\n",
              loadAverage());
  return 0;
}

}  // namespace weft::app
