// OBJ readers: valid inputs and every bad case of DESIGN.md §8 (one InputError naming file+line).
#include <catch2/catch.hpp>
#include <filesystem>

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
