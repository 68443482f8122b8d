// Tests of the automatic weave graphs (weft/auto_graph.hpp, `weft graph`) on fixtures made here:
// icospheres, an ellipsoid, a torus, an open hemisphere and a flat square patch. Properties:
// interior valence 4 and boundary valence 2, nodes on the target, the valence defects of the base
// mesh sum to 6 chi (triangles) or 4 chi (quads), the graph traces into a RibbonNetwork, and the
// median graph edge is about spacing / 2. Also the CLI's exit codes and one-line errors.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <sys/wait.h>

#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/auto_graph.hpp"
#include "weft/errors.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"

namespace {

using weft::TriangleMesh;
using Vec3 = Eigen::Vector3d;

TriangleMesh fromLists(const std::vector<Vec3>& V, const std::vector<std::array<int, 3>>& F) {
  TriangleMesh m;
  m.V.resize(static_cast<Eigen::Index>(V.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = V[i];
  m.F.resize(static_cast<Eigen::Index>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f)
    m.F.row(static_cast<Eigen::Index>(f)) << F[f][0], F[f][1], F[f][2];
  return m;
}

// Unit icosphere: icosahedron, `levels` 1:4 subdivisions, vertices pushed to the sphere.
TriangleMesh icosphere(int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> V = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> F = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : V) v.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V.push_back((0.5 * (V[a] + V[b])).normalized());
      return mid[key] = static_cast<int>(V.size()) - 1;
    };
    std::vector<std::array<int, 3>> G;
    for (auto& f : F) {
      int a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      G.push_back({f[0], a, c});
      G.push_back({f[1], b, a});
      G.push_back({f[2], c, b});
      G.push_back({a, b, c});
    }
    F = G;
  }
  return fromLists(V, F);
}

// Torus with major radius R, minor r, n x m quads split into triangles.
TriangleMesh torus(double R, double r, int n, int m) {
  std::vector<Vec3> V;
  std::vector<std::array<int, 3>> F;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      V.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  auto id = [&](int i, int j) { return ((i + n) % n) * m + (j + m) % m; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      F.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      F.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return fromLists(V, F);
}

// Open hemisphere: the faces of an icosphere whose centroid has z > 0.05, reindexed.
TriangleMesh hemisphere(int levels) {
  TriangleMesh s = icosphere(levels);
  std::vector<Vec3> V;
  std::vector<std::array<int, 3>> F;
  std::vector<int> map(static_cast<size_t>(s.V.rows()), -1);
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    Vec3 c = (s.V.row(s.F(f, 0)) + s.V.row(s.F(f, 1)) + s.V.row(s.F(f, 2))) / 3.0;
    if (c.z() <= 0.05) continue;
    std::array<int, 3> t;
    for (int k = 0; k < 3; ++k) {
      int v = s.F(f, k);
      if (map[v] < 0) {
        map[v] = static_cast<int>(V.size());
        V.push_back(s.V.row(v));
      }
      t[k] = map[v];
    }
    F.push_back(t);
  }
  return fromLists(V, F);
}

// Flat unit square [0,1]^2 in the z = 0 plane, n x n cells.
TriangleMesh squarePatch(int n) {
  std::vector<Vec3> V;
  std::vector<std::array<int, 3>> F;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) V.emplace_back(double(i) / n, double(j) / n, 0.0);
  auto id = [&](int i, int j) { return i * (n + 1) + j; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      F.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      F.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return fromLists(V, F);
}

double distanceToMesh(const Vec3& p, const TriangleMesh& m) { return weft::test::bruteForceDistance(p, m); }

std::vector<int> graphValences(const weft::WeaveGraph& g) {
  std::vector<int> val(g.nodes.size(), 0);
  for (const auto& e : g.edges) ++val[e[0]], ++val[e[1]];
  return val;
}

double medianEdgeLength(const weft::WeaveGraph& g) {
  std::vector<double> len;
  for (const auto& e : g.edges) len.push_back((g.nodes[e[0]] - g.nodes[e[1]]).norm());
  std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
  return len[len.size() / 2];
}

// Independent recount of sum(regular - valence) and chi from the returned base mesh.
void checkValenceDefects(const weft::AutoGraphResult& r, int regularInterior, int regularBoundary,
                         int expectedChi) {
  std::vector<int> valence;
  std::vector<bool> boundary;
  weft::polygonMeshValences(r.base, valence, boundary);
  long sum = 0;
  for (size_t v = 0; v < valence.size(); ++v) sum += (boundary[v] ? regularBoundary : regularInterior) - valence[v];
  std::set<std::pair<int, int>> edges;
  for (const auto& f : r.base.faces)
    for (size_t i = 0; i < f.size(); ++i) edges.insert(std::minmax(f[i], f[(i + 1) % f.size()]));
  long chi = static_cast<long>(r.base.V.rows()) - static_cast<long>(edges.size()) +
             static_cast<long>(r.base.faces.size());
  CHECK(chi == expectedChi);
  CHECK(r.stats.eulerCharacteristic == expectedChi);
  CHECK(sum == static_cast<long>(regularInterior) * expectedChi);
  CHECK(r.stats.valenceDefectSum == sum);
}

// Properties every generated graph must have.
void checkGraph(const weft::AutoGraphResult& r, const TriangleMesh& target, double spacing, bool closed) {
  const weft::WeaveGraph& g = r.graph;
  REQUIRE(g.nodes.size() > 10);
  // Valences: 4 inside, 2 at boundary crossings; never 1 or 3 for a medial graph.
  std::vector<int> val = graphValences(g);
  int v2 = 0, v4 = 0;
  for (int v : val) {
    CHECK((v == 2 || v == 4));
    if (v == 2) ++v2;
    if (v == 4) ++v4;
  }
  if (closed) CHECK(v2 == 0);
  else CHECK(v2 > 0);
  CHECK(v4 > v2);
  // Nodes on the target.
  const double diag = weft::boundingBoxDiagonal(target.V);
  double worst = 0;
  for (const auto& p : g.nodes) worst = std::max(worst, distanceToMesh(p, target));
  CHECK(worst < 1e-6 * diag);
  // Spacing: medial edges join midpoints of edges of length ~L.
  double med = medianEdgeLength(g);
  CHECK(med > spacing / 2 / 1.5);
  CHECK(med < spacing / 2 * 1.5);
  CHECK(r.stats.medianGraphEdge == Approx(med));
  // The graph validates again and traces into ribbons.
  weft::WeaveGraph copy = g;
  REQUIRE_NOTHROW(weft::validateAndMergeGraph(copy, "generated"));
  CHECK(copy.nodes.size() == g.nodes.size());
  weft::RibbonNetwork net = weft::RibbonNetwork::build(g, "generated");
  weft::RibbonNetworkStats st = net.stats(20);
  CHECK(st.crossings == static_cast<int>(g.nodes.size()));
  CHECK(st.segments == static_cast<int>(g.edges.size()));
  CHECK(st.ribbons > 0);
  CHECK(r.stats.crossings == st.crossings);
  CHECK(r.stats.ribbons == st.ribbons);
  CHECK(r.stats.openRibbons == st.openRibbons);
  CHECK(r.stats.overUnderConflicts == st.conflicts);
  if (closed) CHECK(st.openRibbons == 0);
  else CHECK(st.openRibbons > 0);
}

}  // namespace

TEST_CASE("medial graph of small hand-made meshes", "[auto_graph]") {
  // Two triangles sharing an edge: 5 edges -> 5 nodes; 6 medial edges; the shared edge's node has
  // valence 4, the 4 boundary nodes valence 2.
  weft::PolygonMesh two;
  two.V.resize(4, 3);
  two.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
  two.faces = {{0, 1, 2}, {1, 3, 2}};
  std::vector<std::array<int, 2>> ev;
  weft::WeaveGraph g = weft::medialGraph(two, &ev);
  REQUIRE(g.nodes.size() == 5);
  CHECK(g.edges.size() == 6);
  std::vector<int> val = graphValences(g);
  for (size_t i = 0; i < ev.size(); ++i) {
    bool shared = (ev[i] == std::array<int, 2>{1, 2});
    CHECK(val[i] == (shared ? 4 : 2));
    CHECK((g.nodes[i] - 0.5 * (Vec3(two.V.row(ev[i][0])) + Vec3(two.V.row(ev[i][1])))).norm() < 1e-15);
  }
  // A quad: 4 nodes in a cycle.
  weft::PolygonMesh quad;
  quad.V = two.V;
  quad.faces = {{0, 1, 3, 2}};
  weft::WeaveGraph gq = weft::medialGraph(quad);
  CHECK(gq.nodes.size() == 4);
  CHECK(gq.edges.size() == 4);
  // Octahedron: the medial graph is the cuboctahedron (12 nodes of valence 4, 24 edges), whose
  // ribbons are 4 closed great circles... traced here as 4 closed ribbons.
  weft::PolygonMesh octa;
  octa.V.resize(6, 3);
  octa.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  octa.faces = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  weft::WeaveGraph go = weft::medialGraph(octa);
  REQUIRE(go.nodes.size() == 12);
  CHECK(go.edges.size() == 24);
  for (int v : graphValences(go)) CHECK(v == 4);
  weft::RibbonNetwork net = weft::RibbonNetwork::build(go, "octahedron");
  CHECK(net.stats(20).ribbons == 4);
  CHECK(net.stats(20).closedRibbons == 4);
}

TEST_CASE("triaxial graph on closed surfaces: sphere, ellipsoid, torus", "[auto_graph]") {
  weft::AutoGraphOptions opt;
  opt.pattern = weft::WeavePattern::Triaxial;
  SECTION("icosphere") {
    TriangleMesh s = icosphere(3);
    opt.spacing = 0.35;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    checkGraph(r, s, opt.spacing, true);
    checkValenceDefects(r, 6, 4, 2);
    CHECK(r.stats.boundaryLoops == 0);
    CHECK(r.stats.singularities >= 12);  // a sphere needs at least 12 pentagons
    CHECK(r.graph.nodes.size() == static_cast<size_t>(r.stats.baseEdges));
  }
  SECTION("ellipsoid") {
    TriangleMesh s = icosphere(3);
    for (Eigen::Index i = 0; i < s.V.rows(); ++i) s.V.row(i) = s.V.row(i).cwiseProduct(Eigen::RowVector3d(1.5, 1.0, 0.7));
    opt.spacing = 0.3;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    checkGraph(r, s, opt.spacing, true);
    checkValenceDefects(r, 6, 4, 2);
  }
  SECTION("torus") {
    TriangleMesh s = torus(1.0, 0.4, 48, 16);
    opt.spacing = 0.25;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    checkGraph(r, s, opt.spacing, true);
    checkValenceDefects(r, 6, 4, 0);
  }
}

TEST_CASE("triaxial graph on open surfaces: hemisphere and square patch", "[auto_graph]") {
  weft::AutoGraphOptions opt;
  SECTION("hemisphere") {
    TriangleMesh s = hemisphere(3);
    opt.spacing = 0.25;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    checkGraph(r, s, opt.spacing, false);
    checkValenceDefects(r, 6, 4, 1);
    CHECK(r.stats.boundaryLoops == 1);
  }
  SECTION("square patch") {
    TriangleMesh s = squarePatch(10);
    opt.spacing = 0.12;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    checkGraph(r, s, opt.spacing, false);
    checkValenceDefects(r, 6, 4, 1);
    for (const auto& p : r.graph.nodes) CHECK(std::abs(p.z()) < 1e-12);
  }
}

TEST_CASE("biaxial graph: all-quad base mesh, sphere and square patch", "[auto_graph]") {
  weft::AutoGraphOptions opt;
  opt.pattern = weft::WeavePattern::Biaxial;
  SECTION("icosphere") {
    TriangleMesh s = icosphere(3);
    opt.spacing = 0.3;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    for (const auto& f : r.base.faces) CHECK(f.size() == 4);
    checkGraph(r, s, opt.spacing, true);
    checkValenceDefects(r, 4, 3, 2);
    // The rhombus pairing leaves few triangles, so most quad-mesh vertices are regular.
    CHECK(r.stats.unpairedTriangles < r.stats.remeshedFaces / 5);
    CHECK(r.stats.singularities < r.stats.baseVertices / 4);
  }
  SECTION("hemisphere") {
    TriangleMesh s = hemisphere(3);
    opt.spacing = 0.25;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    for (const auto& f : r.base.faces) CHECK(f.size() == 4);
    checkGraph(r, s, opt.spacing, false);
    checkValenceDefects(r, 4, 3, 1);
  }
  SECTION("square patch") {
    TriangleMesh s = squarePatch(10);
    opt.spacing = 0.12;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    for (const auto& f : r.base.faces) CHECK(f.size() == 4);
    checkGraph(r, s, opt.spacing, false);
    checkValenceDefects(r, 4, 3, 1);
  }
}

TEST_CASE("auto graph on a surface thinner than the spacing keeps nodes on their own sheet",
          "[auto_graph]") {
  // A flat ellipsoid 2 x 2 x 0.2: its two faces are closer than the spacing, so a plain
  // closest-point projection of a face centre could land on the opposite face and fold the weave.
  TriangleMesh s = icosphere(4);
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) s.V(i, 2) *= 0.1;
  for (auto pattern : {weft::WeavePattern::Triaxial, weft::WeavePattern::Biaxial}) {
    weft::AutoGraphOptions opt;
    opt.pattern = pattern;
    opt.spacing = 0.3;
    weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
    INFO(weft::weavePatternName(pattern));
    checkGraph(r, s, opt.spacing, true);
    checkValenceDefects(r, pattern == weft::WeavePattern::Biaxial ? 4 : 6,
                        pattern == weft::WeavePattern::Biaxial ? 3 : 4, 2);
    CHECK(r.stats.distortedCrossings == 0);
    // (Over/under conflicts are not asserted here: at the sharp rim neighbouring crossing normals
    // legitimately differ by more than 90 degrees, which RibbonNetwork's BFS normal consistency
    // cannot tell from a flip.)
  }
}

TEST_CASE("auto graph rejects unusable spacings and targets", "[auto_graph]") {
  TriangleMesh s = icosphere(2);
  weft::AutoGraphOptions opt;
  opt.spacing = 0;
  CHECK_THROWS_AS(weft::generateWeaveGraph(s, opt), weft::InputError);
  opt.spacing = -0.1;
  CHECK_THROWS_AS(weft::generateWeaveGraph(s, opt), weft::InputError);
  opt.spacing = std::nan("");
  CHECK_THROWS_AS(weft::generateWeaveGraph(s, opt), weft::InputError);
  opt.spacing = 10.0;  // larger than half the bounding-box diagonal
  CHECK_THROWS_AS(weft::generateWeaveGraph(s, opt), weft::InputError);
  opt.spacing = 1e-4;  // billions of crossings
  CHECK_THROWS_AS(weft::generateWeaveGraph(s, opt), weft::InputError);
  // Two disjoint spheres: one graph cannot cover both.
  TriangleMesh two = icosphere(2);
  TriangleMesh both;
  both.V.resize(2 * two.V.rows(), 3);
  both.V << two.V, (two.V.rowwise() + Eigen::RowVector3d(3, 0, 0));
  both.F.resize(2 * two.F.rows(), 3);
  both.F << two.F, (two.F.array() + static_cast<int>(two.V.rows())).matrix();
  opt.spacing = 0.4;
  opt.sourceName = "two.obj";
  try {
    weft::generateWeaveGraph(both, opt);
    FAIL("two components accepted");
  } catch (const weft::InputError& e) {
    CHECK(std::string(e.what()).find("two.obj") != std::string::npos);
    CHECK(std::string(e.what()).find("connected components") != std::string::npos);
  }
  CHECK(weft::parseWeavePattern("biaxial") == weft::WeavePattern::Biaxial);
  CHECK_THROWS_AS(weft::parseWeavePattern("hexagonal"), weft::InputError);
}

namespace {
struct CliResult {
  int code;
  std::string err;
};
CliResult runWeft(const std::string& args, const std::filesystem::path& dir) {
  auto errPath = dir / "stderr.txt";
  std::string cmd = "\"" + weft::test::weftBinary() + "\" " + args + " > \"" + (dir / "stdout.txt").string() +
                    "\" 2> \"" + errPath.string() + "\"";
  int status = std::system(cmd.c_str());
  std::ifstream in(errPath);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}
int lineCount(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }
}  // namespace

TEST_CASE("weft graph command: output and one-line errors", "[auto_graph][cli]") {
  auto dir = weft::test::tempDir("graph-cli");
  TriangleMesh s = icosphere(3);
  const std::string target = (dir / "sphere.obj").string();
  weft::writeSurfaceObj(s, target);
  const std::string out = (dir / "g.obj").string();
  CliResult ok = runWeft("graph --target " + target + " --pattern triaxial --spacing 0.35 --out " + out, dir);
  REQUIRE(ok.code == 0);
  weft::WeaveGraph g = weft::readGraphObj(out);
  for (int v : graphValences(g)) CHECK(v == 4);
  CHECK(weft::RibbonNetwork::build(g, out).stats(20).closedRibbons > 0);
  // Physical spacing with --size: the sphere's extent 2 model units = 200mm, 35mm = 0.35.
  const std::string out2 = (dir / "g2.obj").string();
  CliResult phys = runWeft("graph --target " + target + " --pattern biaxial --spacing 35mm --size 200mm --out " + out2, dir);
  CHECK(phys.code == 0);
  CHECK(std::filesystem::exists(out2));

  const std::string bad = (dir / "bad.obj").string();
  for (const std::string& args :
       {"graph --target " + target + " --pattern hexagonal --spacing 0.3 --out " + bad,
        "graph --target " + target + " --spacing 30mm --out " + bad,
        "graph --target " + target + " --spacing -1 --out " + bad,
        "graph --target " + target + " --spacing 0.3 --size 250 --out " + bad,
        "graph --target " + target + " --spacing 0.3furlong --out " + bad,
        "graph --target " + target + " --spacing 50 --out " + bad,
        "graph --target " + (dir / "missing.obj").string() + " --spacing 0.3 --out " + bad,
        "graph --target " + target + " --spacing 0.3 --out " + (dir / "no" / "such" / "g.obj").string()}) {
    CliResult r = runWeft(args, dir);
    INFO(args << " -> " << r.err);
    CHECK(r.code == 2);
    CHECK(lineCount(r.err) == 1);
    CHECK_FALSE(std::filesystem::exists(bad));
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("triaxial graph on the reference torus has chi = 0 defects", "[auto_graph][reference]") {
  WEFT_REQUIRE_REFERENCE(ref);
  TriangleMesh s = weft::readSurfaceObj((ref / "regular_torus_1" / "surface.obj").string());
  weft::AutoGraphOptions opt;
  opt.spacing = 0.36;  // the authors' graph has median edge ~0.18
  weft::AutoGraphResult r = weft::generateWeaveGraph(s, opt);
  std::vector<int> val = graphValences(r.graph);
  for (int v : val) CHECK(v == 4);
  checkValenceDefects(r, 6, 4, 0);
  weft::RibbonNetwork net = weft::RibbonNetwork::build(r.graph, "torus");
  CHECK(net.stats(20).openRibbons == 0);
}
