// OBJ readers: valid inputs and every bad case of DESIGN.md §8 (one InputError naming file+line).
#include <catch2/catch.hpp>
#include <filesystem>
#include <sstream>

#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/errors.hpp"
#include "weft/mesh_io.hpp"

using namespace weft;
using weft::test::writeText;

namespace {
std::string surfaceError(const std::string& path) {
  try {
    readSurfaceObj(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
std::string graphError(const std::string& path) {
  try {
    readGraphObj(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("surface OBJ: polygons triangulated, vt/vn/groups ignored, negative indices") {
  auto dir = weft::test::tempDir("objs");
  auto p = writeText((dir / "quad.obj").string(),
                     "# a quad and a triangle\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\r\n"
                     "vt 0 0\nvn 0 0 1\ng grp\nusemtl m\ns 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\nv 2 0 0\nf -1 2 3\n");
  TriangleMesh m = readSurfaceObj(p);
  REQUIRE(m.V.rows() == 5);
  REQUIRE(m.F.rows() == 3);
  CHECK(m.F(2, 0) == 4);
  CHECK(boundingBoxDiagonal(m.V) == Approx(std::sqrt(5.0)));
}

TEST_CASE("surface OBJ: every bad input names the file and the line") {
  auto dir = weft::test::tempDir("badobj");
  struct Case { const char* name; std::string text; const char* expect; };
  std::vector<Case> cases = {
      {"empty", "", "empty file"},
      {"nan", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", ":2: vertex coordinate is not finite"},
      {"inf", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", ":3: vertex coordinate is not finite"},
      {"word", "v 0 0 zero\n", ":1: vertex coordinate 'zero' is not a number"},
      {"short", "v 0 0\n", ":1: vertex needs 3 coordinates"},
      {"range", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ":4: index 4 out of range"},
      {"zero", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ":4: index 0 out of range"},
      {"overflow", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n", ":4: index"},
      {"floatidx", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.5\n", "not an integer"},
      {"repeat", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n", ":4: face repeats vertex"},
      {"twoverts", "v 0 0 0\nv 1 0 0\nf 1 2\n", ":3: face needs at least 3"},
      {"nofaces", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"},
      {"binary", std::string("v 0 0 0\n\x01\x02\x00\xff garbage", 20), ":2: binary content"},
      {"graph", "v 0 0 0\nv 1 0 0\nl 1 2\n", ":3: line element in a surface file"},
      {"flat", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "zero-size"},
  };
  for (auto& c : cases) {
    INFO(c.name);
    auto p = writeText((dir / (std::string(c.name) + ".obj")).string(), c.text);
    std::string err = surfaceError(p);
    CHECK(err.find(p) == 0);
    CHECK(err.find(c.expect) != std::string::npos);
  }
  // A 10 MB line is refused quickly.
  auto big = writeText((dir / "bigline.obj").string(), "v 0 0 0 " + std::string(10 << 20, '1') + "\n");
  CHECK(surfaceError(big).find(":1: line longer than 1 MiB") != std::string::npos);
  CHECK(surfaceError((dir / "missing.obj").string()).find("no such file") != std::string::npos);
  CHECK(surfaceError(dir.string()).find("is a directory") != std::string::npos);
}

TEST_CASE("graph OBJ: float indices, polylines, duplicate nodes merged") {
  auto dir = weft::test::tempDir("graph");
  // Square with a duplicate of node 1 (within 1e-7) used by one edge.
  auto p = writeText((dir / "g.obj").string(),
                     "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1e-7 0 0\nl 1.0 2.0\nl 2 3 4\nl 4 5\n");
  WeaveGraph g = readGraphObj(p);
  CHECK(g.nodes.size() == 4);
  CHECK(g.edges.size() == 4);
  for (auto& e : g.edges) CHECK(e[0] != e[1]);
}

TEST_CASE("graph OBJ: every bad input names the file and the problem") {
  auto dir = weft::test::tempDir("badgraph");
  struct Case { const char* name; std::string text; const char* expect; };
  std::vector<Case> cases = {
      {"empty", "", "empty file"},
      {"noedges", "v 0 0 0\nv 1 0 0\n", "no edges"},
      {"selfloop", "v 0 0 0\nv 1 0 0\nl 1 2\nl 2 2\n", ":4: self-loop"},
      {"zerolen", "v 0 0 0\nv 1 0 0\nv 1 0 1e-9\nl 1 2\nl 2 3\n", ":5: zero-length edge"},
      {"dupedge", "v 0 0 0\nv 1 0 0\nv 2 0 0\nl 1 2\nl 2 3\nl 2 1\n", ":6: duplicate edge"},
      {"valence5", "v 0 0 0\nv 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nl 1 2\nl 1 3\nl 1 4\nl 1 5\nl 1 6\n",
       "valence 5"},
      {"disconnected", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 5 0 0\nv 6 0 0\nv 7 0 0\nl 1 2\nl 2 3\nl 4 5\nl 5 6\n",
       "disconnected"},
      {"isolated", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 9 9 9\nl 1 2\nl 2 3\n", "node 4 is not on any edge"},
      {"range", "v 0 0 0\nv 1 0 0\nl 1 3\n", ":3: index 3 out of range"},
      {"fracidx", "v 0 0 0\nv 1 0 0\nl 1 1.5\n", ":3: index '1.5' is not an integer"},
      {"nan", "v 0 0 nan\nv 1 0 0\nl 1 2\n", ":1: vertex coordinate is not finite"},
      {"face", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ":4: face element in a graph file"},
      {"nocrossing", "v 0 0 0\nv 1 0 0\nl 1 2\n", "no crossings"},
  };
  for (auto& c : cases) {
    INFO(c.name);
    auto p = writeText((dir / (std::string(c.name) + ".obj")).string(), c.text);
    std::string err = graphError(p);
    CHECK(err.find(p) == 0);
    CHECK(err.find(c.expect) != std::string::npos);
  }
}

TEST_CASE("graph writer round trip") {
  auto dir = weft::test::tempDir("graphrt");
  WeaveGraph g = weft::test::planarGridGraph(3);
  validateAndMergeGraph(g, "grid");
  writeGraphObj(g, (dir / "g.obj").string());
  WeaveGraph h = readGraphObj((dir / "g.obj").string());
  REQUIRE(h.nodes.size() == g.nodes.size());
  REQUIRE(h.edges.size() == g.edges.size());
  for (size_t i = 0; i < g.nodes.size(); ++i) CHECK((h.nodes[i] - g.nodes[i]).norm() == 0.0);
  // no temporary files left behind
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) { (void)e; ++files; }
  CHECK(files == 1);
}

TEST_CASE("OBJ readers: a UTF-8 byte-order mark and CR-only line endings read like plain LF files", "[mesh_io][issue23]") {
  const std::string lf = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  std::string cr = lf;
  for (auto& c : cr)
    if (c == '\n') c = '\r';
  for (const std::string& text : {"\xEF\xBB\xBF" + lf, cr, "\xEF\xBB\xBF" + cr}) {
    TriangleMesh m = parseSurfaceObj(text, "t.obj");
    CHECK(m.V.rows() == 4);
    CHECK(m.F.rows() == 2);
  }
  // line numbers count CR-only lines: the bad index is on line 5
  std::string bad = "v 0 0 0\rv 1 0 0\rv 0 1 0\r# c\rf 1 2 9\r";
  try {
    parseSurfaceObj(bad, "b.obj");
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("b.obj:5: index 9 out of range") != std::string::npos);
  }
  const std::string g = "\xEF\xBB\xBFv 0 0 0\r\nv 1 0 0\r\nv 2 0 0\r\nl 1 2 3\r\n";
  CHECK(parseGraphObj(g, "g.obj").nodes.size() == 3);
  std::string gcr = "v 0 0 0\rv 1 0 0\rv 2 0 0\rl 1 2 3\r";
  CHECK(parseGraphObj(gcr, "g.obj").edges.size() == 2);
}

TEST_CASE("surface OBJ: vertices on no face are dropped (the bounding box comes from the faces)", "[mesh_io][issue23]") {
  TriangleMesh m = parseSurfaceObj("v 0 0 0\nv 50 50 50\nv 1 0 0\nv 0 1 0\nf 1 3 4\n", "stray.obj");
  REQUIRE(m.V.rows() == 3);
  CHECK(boundingBoxDiagonal(m.V) == Approx(std::sqrt(2.0)));
  CHECK(m.F(0, 1) == 1);
  CHECK(m.F(0, 2) == 2);
}

TEST_CASE("graph OBJ: merging is relative to the graph's size, and a duplicate made by merging says so", "[mesh_io][issue23]") {
  // the same graph at scale 1e-6 (edges 3e-7): no node merged
  for (double s : {1e-6, 1.0, 1e6}) {
    std::ostringstream os;
    os.precision(17);
    for (int i = 0; i < 3; ++i) os << "v " << 0.3 * i * s << " 0 0\n";
    os << "v " << 0.3 * s << " " << 0.3 * s << " 0\nl 1 2 3\nl 2 4\n";
    INFO("scale " << s);
    WeaveGraph g = parseGraphObj(os.str(), "g.obj");
    CHECK(g.nodes.size() == 4);
    CHECK(g.edges.size() == 3);
  }
  // node 3 sits on node 2 (1e-9 apart): edge 1-3 on line 6 repeats edge 1-2 on line 5
  try {
    parseGraphObj("v 0 0 0\nv 1 0 0\nv 1 1e-9 0\nv 2 0 0\nl 1 2\nl 1 3\nl 2 4\n", "m.obj");
    FAIL("accepted");
  } catch (const InputError& e) {
    const std::string w = e.what();
    CHECK(w.find("m.obj:6: duplicate edge between nodes 1 and 3") != std::string::npos);
    CHECK(w.find("on line 5") != std::string::npos);
    CHECK(w.find("node 3 is merged with node 2") != std::string::npos);
  }
}

TEST_CASE("non-manifold surfaces are named as such", "[mesh_io][issue23]") {
  TriangleMesh bow = parseSurfaceObj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 2 0\nv 3 2 0\nf 1 2 3\nf 3 4 5\n", "bow.obj");
  CHECK(nonManifoldProblem(bow).find("non-manifold vertex 3") != std::string::npos);
  TriangleMesh fin = parseSurfaceObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n", "fin.obj");
  CHECK(nonManifoldProblem(fin).find("non-manifold edge between vertices 1 and 2") != std::string::npos);
  TriangleMesh sq = parseSurfaceObj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "sq.obj");
  CHECK(nonManifoldProblem(sq).empty());
}
