// Tests of the weave graph statistics (weft/graph/graph_stats.hpp) against hand counts on small
// fixtures made here: a flat square grid (biaxial), a flat kagome patch (triaxial, the medial graph
// of a hexagonal patch of the triangular lattice) and the icosidodecahedron (the medial graph of
// the icosahedron: 12 pentagonal holes, 6 closed ribbons of 10 crossings).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <sys/wait.h>

#include "test_support.hpp"
#include "weft/auto_graph.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/graph/graph_stats.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"

namespace {

using Vec3 = Eigen::Vector3d;

weft::WeaveGraph squareGrid(int n, double a) {
  weft::WeaveGraph g;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) g.nodes.push_back(Vec3(a * i, a * j, 0));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if (i + 1 < n) g.edges.push_back({j * n + i, j * n + i + 1});
      if (j + 1 < n) g.edges.push_back({j * n + i, (j + 1) * n + i});
    }
  weft::validateAndMergeGraph(g, "grid");
  return g;
}

// Hexagonal patch of the triangular lattice (edge a) of radius R, as a polygon mesh.
weft::PolygonMesh hexPatch(int R, double a) {
  std::map<std::pair<int, int>, int> id;
  std::vector<Vec3> V;
  const auto inside = [&](int q, int r) { return std::abs(q) <= R && std::abs(r) <= R && std::abs(q + r) <= R; };
  for (int q = -R; q <= R; ++q)
    for (int r = -R; r <= R; ++r)
      if (inside(q, r)) {
        id[{q, r}] = int(V.size());
        V.push_back(Vec3(a * (q + 0.5 * r), a * (std::sqrt(3.0) / 2 * r), 0));
      }
  weft::PolygonMesh m;
  m.V.resize(Eigen::Index(V.size()), 3);
  for (size_t k = 0; k < V.size(); ++k) m.V.row(Eigen::Index(k)) = V[k];
  for (int q = -R; q <= R; ++q)
    for (int r = -R; r <= R; ++r) {
      if (inside(q, r) && inside(q + 1, r) && inside(q, r + 1)) m.faces.push_back({id[{q, r}], id[{q + 1, r}], id[{q, r + 1}]});
      if (inside(q + 1, r) && inside(q + 1, r + 1) && inside(q, r + 1))
        m.faces.push_back({id[{q + 1, r}], id[{q + 1, r + 1}], id[{q, r + 1}]});
    }
  return m;
}

weft::PolygonMesh toPolygonMesh(const weft::TriangleMesh& t) {
  weft::PolygonMesh m;
  m.V = t.V;
  for (int f = 0; f < t.F.rows(); ++f) m.faces.push_back({t.F(f, 0), t.F(f, 1), t.F(f, 2)});
  return m;
}

}  // namespace

TEST_CASE("graph stats: flat square grid (biaxial) equals the hand count", "[graph_stats]") {
  const int n = 7;
  const double a = 0.5;
  const weft::RibbonNetwork net = weft::RibbonNetwork::build(squareGrid(n, a));
  weft::GraphStatsOptions opt;
  opt.spacing = 2 * a;  // biaxial: ribbons L/2 apart
  const weft::WeaveGraphStats s = weft::computeWeaveGraphStats(net, opt);
  CHECK(s.pattern == weft::WeavePattern::Biaxial);
  CHECK(s.crossings == n * n);
  CHECK(s.ribbons == 2 * n);
  CHECK(s.openRibbons == 2 * n);
  CHECK(s.closedRibbons == 0);
  CHECK(s.crossingsPerRibbonMedian == n);
  CHECK(s.crossingsPerRibbonMax == n);
  // faces of a planar graph: (n-1)^2 squares + the outer face; interior = not touching the border
  CHECK(s.faces == (n - 1) * (n - 1) + 1);
  CHECK(s.interiorFaces == (n - 3) * (n - 3));
  CHECK(s.interiorFacesBySides.at(4) == (n - 3) * (n - 3));
  CHECK(s.singularHoleCount() == 0);
  CHECK(s.spacingSamples == 2 * (n - 3) * (n - 3));
  CHECK(s.spacingMedian == Approx(a));
  CHECK(s.spacingDeviationMax == Approx(0.0).margin(1e-12));
  CHECK(s.angleSamples == (n - 2) * (n - 2));
  CHECK(s.angleDeviationMean == Approx(0.0).margin(1e-9));
  // a sheared grid: the family angle deviates by the shear angle
  weft::WeaveGraph sheared = squareGrid(n, a);
  for (auto& p : sheared.nodes) p.x() += std::tan(10.0 * M_PI / 180) * p.y();
  const weft::WeaveGraphStats s2 = weft::computeWeaveGraphStats(weft::RibbonNetwork::build(sheared), opt);
  CHECK(s2.angleDeviationMean == Approx(10.0).epsilon(1e-9));
  CHECK(s2.singularHoleCount() == 0);
}

TEST_CASE("graph stats: flat kagome patch (triaxial) equals the hand count", "[graph_stats]") {
  const double a = 1.0;
  const weft::PolygonMesh base = hexPatch(3, a);
  REQUIRE(base.V.rows() == 37);
  REQUIRE(base.faces.size() == 54);
  const weft::WeaveGraph g = weft::medialGraph(base);
  const weft::RibbonNetwork net = weft::RibbonNetwork::build(g);
  weft::GraphStatsOptions opt;
  opt.spacing = a;
  const weft::WeaveGraphStats s = weft::computeWeaveGraphStats(net, opt);
  CHECK(s.pattern == weft::WeavePattern::Triaxial);
  CHECK(s.crossings == 90);      // one node per base edge: V + F - 1
  CHECK(s.ribbons == 18);        // 6 midlines between the 7 lattice rows, per direction
  CHECK(s.openRibbons == 18);
  CHECK(s.interiorFacesBySides.at(6) == 19);  // the interior base vertices
  CHECK(s.interiorFacesBySides.at(3) == 36);  // base triangles without a boundary edge
  CHECK(s.interiorFaces == 55);
  CHECK(s.singularHoleCount() == 0);
  CHECK(s.spacingMedian == Approx(std::sqrt(3.0) / 2 * a));
  CHECK(s.spacingDeviationMax == Approx(0.0).margin(1e-9));
  CHECK(s.angleDeviationMax == Approx(0.0).margin(1e-9));
  CHECK(s.crossingsPerRibbonMax == 12);  // the midline of rows 0 and 1: 11 triangles, 12 slanted edges
}

TEST_CASE("graph stats: icosidodecahedron has 12 pentagonal holes and 6 closed ribbons", "[graph_stats]") {
  const weft::WeaveGraph g = weft::medialGraph(toPolygonMesh(weft::makeIcosphere(0)));
  const weft::RibbonNetwork net = weft::RibbonNetwork::build(g);
  const weft::WeaveGraphStats s = weft::computeWeaveGraphStats(net);
  CHECK(s.pattern == weft::WeavePattern::Triaxial);
  CHECK(s.crossings == 30);
  CHECK(s.ribbons == 6);
  CHECK(s.closedRibbons == 6);
  CHECK(s.crossingsPerRibbonMedian == 10);
  CHECK(s.crossingsPerRibbonMax == 10);
  CHECK(s.faces == 32);  // Euler: 30 - 60 + F = 2
  CHECK(s.interiorFacesBySides.at(3) == 20);
  CHECK(s.interiorFacesBySides.at(5) == 12);
  CHECK(s.singularHoleCount() == 12);
  CHECK(s.singularHolesBySides().at(5) == 12);
  for (const auto& h : s.singularHoles) CHECK(h.position.norm() > 0.5);  // centroids of pentagons
  const auto j = weft::weaveGraphStatsJson(s);
  CHECK(j["singular_holes_by_sides"]["5"] == 12);
  CHECK(j["singular_hole_list"].size() == 12);
}

TEST_CASE("weft graph --json and weft inspect report the weave statistics", "[graph_stats][cli]") {
  const auto dir = weft::test::tempDir("graph-stats-cli");
  const std::string target = (dir / "sphere.obj").string(), graph = (dir / "g.obj").string();
  weft::writeSurfaceObj(weft::makeIcosphere(3), target);
  const auto run = [&](const std::string& args) {
    const std::string cmd = "\"" + weft::test::weftBinary() + "\" " + args + " > \"" + (dir / "out.txt").string() +
                            "\" 2>&1";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  REQUIRE(run("graph --method isotropic --target \"" + target + "\" --spacing 0.3 --out \"" + graph + "\" --json \"" +
              (dir / "g.json").string() + "\"") == 0);
  const auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const nlohmann::json g = nlohmann::json::parse(slurp(dir / "g.json"));
  CHECK(g["method"] == "isotropic");
  const nlohmann::json& s = g["stats"];
  CHECK(s["pattern"] == "triaxial");
  CHECK(s["crossings"].get<int>() > 100);
  CHECK(s["crossings_per_ribbon_max"].get<int>() >= s["crossings_per_ribbon_median"].get<double>());
  CHECK(s["singular_hole_list"].size() == size_t(s["singular_holes"].get<int>()));
  CHECK(s["spacing_reference"].get<double>() == Approx(0.3 * std::sqrt(3.0) / 2));
  CHECK(slurp(dir / "out.txt").find("singular holes") != std::string::npos);
  // inspect: the same numbers for the same graph (its pattern detected, spacing vs the median)
  REQUIRE(run("inspect --target \"" + target + "\" --graph \"" + graph + "\" --json \"" + (dir / "i.json").string() +
              "\"") == 0);
  const nlohmann::json i = nlohmann::json::parse(slurp(dir / "i.json"));
  const nlohmann::json& w = i["weave_stats"];
  for (const char* k : {"pattern", "crossings", "ribbons", "closed_ribbons", "crossings_per_ribbon_max",
                        "singular_holes", "singular_holes_by_sides", "angle_deviation_mean_deg"})
    CHECK(w[k] == s[k]);
  // a --json into a missing folder is refused before any work
  CHECK(run("graph --target \"" + target + "\" --spacing 0.3 --out \"" + graph + "\" --json \"" +
            (dir / "nope" / "g.json").string() + "\"") == 2);
  std::filesystem::remove_all(dir);
}
