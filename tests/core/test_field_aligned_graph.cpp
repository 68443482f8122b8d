// Tests of the field-aligned weave graphs (AutoGraphOptions::method = FieldAligned; src/graph/
// position_field, lattice_scale, lattice_extraction) on fixtures made here: a sphere and an
// ellipsoid (builtin_targets.hpp), a torus and a flat square. Properties: singular vertices only
// where a smooth field needs them (12 valence-5 on a genus-0 surface, 8 valence-3 for quads, none
// inside a flat patch, with straight ribbons there), valence defects summing to 6 chi / 4 chi, a
// graph that validates and traces into a RibbonNetwork without over/under conflicts, and the
// --crossings control. Also the lattice arithmetic of the position field.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>

#include "../../core/src/graph/position_field.hpp"
#include "weft/auto_graph.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"

namespace {

using weft::TriangleMesh;
using Vec3 = Eigen::Vector3d;

TriangleMesh makeTorus(double R, double r, int n, int m) {
  TriangleMesh t;
  t.V.resize(n * m, 3);
  t.F.resize(2 * n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      t.V.row(i * m + j) << (R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v);
    }
  auto id = [&](int i, int j) { return ((i + n) % n) * m + (j + m) % m; };
  int f = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      t.F.row(f++) << id(i, j), id(i + 1, j), id(i + 1, j + 1);
      t.F.row(f++) << id(i, j), id(i + 1, j + 1), id(i, j + 1);
    }
  return t;
}

TriangleMesh makeSquare(int n) {
  TriangleMesh t;
  t.V.resize((n + 1) * (n + 1), 3);
  t.F.resize(2 * n * n, 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) t.V.row(i * (n + 1) + j) << double(i) / n, double(j) / n, 0.0;
  int f = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      int a = i * (n + 1) + j, b = (i + 1) * (n + 1) + j;
      t.F.row(f++) << a, b, b + 1;
      t.F.row(f++) << a, b + 1, a + 1;
    }
  return t;
}

weft::AutoGraphResult fieldGraph(const TriangleMesh& target, weft::WeavePattern pattern, double spacing) {
  weft::AutoGraphOptions opt;
  opt.method = weft::GraphMethod::FieldAligned;
  opt.pattern = pattern;
  opt.spacing = spacing;
  opt.sourceName = "fixture";
  return weft::generateWeaveGraph(target, opt);
}

// Interior / boundary valence counts of the base mesh.
struct Valences {
  std::vector<int> interior, boundary;
};
Valences baseValences(const weft::PolygonMesh& mesh) {
  std::vector<int> valence;
  std::vector<bool> onBoundary;
  weft::polygonMeshValences(mesh, valence, onBoundary);
  Valences out;
  for (size_t v = 0; v < valence.size(); ++v) (onBoundary[v] ? out.boundary : out.interior).push_back(valence[v]);
  return out;
}

// The graph validates, traces, and its stats agree with a fresh RibbonNetwork.
weft::RibbonNetworkStats checkTraces(const weft::AutoGraphResult& r) {
  weft::WeaveGraph copy = r.graph;
  REQUIRE_NOTHROW(weft::validateAndMergeGraph(copy, "generated"));
  CHECK(copy.nodes.size() == r.graph.nodes.size());
  weft::RibbonNetwork net = weft::RibbonNetwork::build(r.graph, "generated");
  weft::RibbonNetworkStats st = net.stats(20);
  CHECK(st.crossings == r.stats.crossings);
  CHECK(st.ribbons == r.stats.ribbons);
  CHECK(st.conflicts == r.stats.overUnderConflicts);
  return st;
}

int countValence(const std::vector<int>& v, int k) { return static_cast<int>(std::count(v.begin(), v.end(), k)); }

}  // namespace

TEST_CASE("lattice arithmetic of the position field", "[field_graph]") {
  using namespace weft::graph;
  const Vec3 n = Vec3::UnitZ(), q = Vec3::UnitX();
  SECTION("hexagonal lattice: second axis at 60 degrees, rounding to the nearest point") {
    Vec3 t = secondAxis(6, q, n);
    CHECK(t.dot(q) == Approx(0.5));
    CHECK(t.norm() == Approx(1.0));
    const double s = 0.5;
    // A point near o + s (2 q + 1 t) rounds to (2, 1) from any origin representation.
    Vec3 o(0.1, -0.2, 0.0);
    Vec3 p = latticePoint(6, o, q, n, {2, 1}, s) + Vec3(0.05, -0.04, 0.0);
    CHECK(latticeRoundIndex(6, o, q, n, p, s) == Vec2i(2, 1));
    // Every point lies within s / sqrt(3) of the rounded lattice point (the hexagon's circumradius).
    double worst = 0;
    for (int i = 0; i < 400; ++i) {
      Vec3 x(0.013 * i, 0.0071 * i * i - 3.0, 0.0);
      Vec3 r = latticePoint(6, o, q, n, latticeRoundIndex(6, o, q, n, x, s), s);
      worst = std::max(worst, (r - x).norm());
    }
    CHECK(worst <= s / std::sqrt(3.0) + 1e-12);
    CHECK(worst > 0.4 * s);  // the test covers the whole cell
  }
  SECTION("compat orientation picks the closest of the N directions") {
    Vec3 q1 = rotateTangent(q, n, 2.0 * M_PI / 6 + 0.1);  // 60 deg + 0.1 rad
    auto [a, b] = compatOrientation(6, q, n, q1, n);
    CHECK(std::acos(std::clamp(a.dot(b), -1.0, 1.0)) == Approx(0.1).margin(1e-9));
    Vec3 c = alignDirection(4, q, n, rotateTangent(q, n, M_PI + 0.2), n);
    CHECK(std::acos(std::clamp(c.dot(q), -1.0, 1.0)) == Approx(0.2).margin(1e-9));
  }
  SECTION("compat position: lattices shifted by a lattice vector match exactly") {
    const double s = 1.0;
    Vec3 o0(0.2, 0.3, 0.0), o1 = latticePoint(4, o0, q, n, {3, -2}, s);
    LatticePair lp = compatPosition(4, Vec3(0.5, 0.5, 0), n, q, o0, Vec3(0.6, 0.5, 0), n, q, o1, s, s);
    CHECK(lp.error == Approx(0.0).margin(1e-20));
    CHECK(lp.k0 - lp.k1 == Vec2i(3, -2));
  }
}

TEST_CASE("field-aligned triaxial graph on genus-0 surfaces: exactly 12 valence-5 vertices", "[field_graph][slow]") {
  for (double spacing : {0.3, 0.25}) {
    INFO("sphere, spacing " << spacing);
    weft::AutoGraphResult r = fieldGraph(weft::makeIcosphere(4), weft::WeavePattern::Triaxial, spacing);
    Valences v = baseValences(r.base);
    CHECK(v.boundary.empty());
    CHECK(countValence(v.interior, 5) == 12);
    CHECK(r.stats.singularities == 12);
    CHECK(r.stats.eulerCharacteristic == 2);
    CHECK(r.stats.valenceDefectSum == 12);
    weft::RibbonNetworkStats st = checkTraces(r);
    CHECK(st.conflicts == 0);
    CHECK(st.openRibbons == 0);
  }
  INFO("ellipsoid");
  weft::AutoGraphResult r = fieldGraph(weft::makeEllipsoid(1.2, 1.0, 0.8, 4), weft::WeavePattern::Triaxial, 0.3);
  Valences v = baseValences(r.base);
  CHECK(countValence(v.interior, 5) == 12);
  CHECK(r.stats.singularities == 12);
  CHECK(checkTraces(r).conflicts == 0);
}

TEST_CASE("field-aligned biaxial graph on a sphere: 8 valence-3 holes (+ at most one dislocation)",
          "[field_graph]") {
  weft::AutoGraphResult r = fieldGraph(weft::makeIcosphere(4), weft::WeavePattern::Biaxial, 0.35);
  // Valence-3 holes: valence-3 vertices and triangular faces. The quad lattice does not always
  // fit between the 8 singularities: then one 3-5 pair (a dislocation) remains.
  Valences v = baseValences(r.base);
  int triangles = 0, pentagons = 0;
  for (const auto& f : r.base.faces) triangles += f.size() == 3 ? 1 : 0, pentagons += f.size() == 5 ? 1 : 0;
  const int threes = countValence(v.interior, 3) + triangles;
  const int fives = countValence(v.interior, 5) + pentagons;
  CHECK(threes - fives == 8);
  CHECK(fives <= 1);
  CHECK(r.stats.irregularFaces == triangles + pentagons);
  CHECK(r.stats.singularities <= 10);
  CHECK(r.stats.valenceDefectSum == 8);
  CHECK(checkTraces(r).conflicts == 0);
}

TEST_CASE("field-aligned graph on a torus: valid, no over/under conflicts", "[field_graph][slow]") {
  const TriangleMesh torus = makeTorus(1.0, 0.45, 96, 48);
  for (auto pattern : {weft::WeavePattern::Triaxial, weft::WeavePattern::Biaxial}) {
    INFO(weft::weavePatternName(pattern));
    weft::AutoGraphResult r = fieldGraph(torus, pattern, 0.3);
    CHECK(r.stats.eulerCharacteristic == 0);
    CHECK(r.stats.valenceDefectSum == 0);
    weft::RibbonNetworkStats st = checkTraces(r);
    CHECK(st.conflicts == 0);
    CHECK(st.openRibbons == 0);
    // Fewer singular vertices than the isotropic remesh at the same spacing.
    weft::AutoGraphOptions iso;
    iso.pattern = pattern;
    iso.spacing = 0.3;
    weft::AutoGraphResult ri = weft::generateWeaveGraph(torus, iso);
    CHECK(r.stats.singularities < ri.stats.singularities);
  }
}

TEST_CASE("field-aligned graph on a flat square: no interior singularity, straight ribbons", "[field_graph]") {
  const TriangleMesh square = makeSquare(40);
  for (auto pattern : {weft::WeavePattern::Triaxial, weft::WeavePattern::Biaxial}) {
    INFO(weft::weavePatternName(pattern));
    weft::AutoGraphResult r = fieldGraph(square, pattern, 0.12);
    const int regular = pattern == weft::WeavePattern::Triaxial ? 6 : 4;
    Valences v = baseValences(r.base);
    REQUIRE(v.interior.size() > 20);
    CHECK(countValence(v.interior, regular) == static_cast<int>(v.interior.size()));
    weft::RibbonNetwork net = weft::RibbonNetwork::build(r.graph, "generated");
    CHECK(net.stats(20).conflicts == 0);
    // Straight: at every crossing more than one spacing inside the square, a ribbon turns by
    // less than 10 degrees.
    const auto& g = r.graph;
    auto inside = [](const Vec3& p) { return std::min({p.x(), p.y(), 1 - p.x(), 1 - p.y()}) > 0.15; };
    double worst = 0;
    int checked = 0;
    for (const auto& ribbon : net.ribbons()) {
      std::vector<Vec3> pts;
      for (int c : ribbon.crossings) pts.push_back(g.nodes[net.crossings()[c].node]);
      for (size_t k = 1; k + 1 < pts.size(); ++k) {
        if (!inside(pts[k - 1]) || !inside(pts[k]) || !inside(pts[k + 1])) continue;
        ++checked;
        Vec3 a = (pts[k] - pts[k - 1]).normalized(), b = (pts[k + 1] - pts[k]).normalized();
        worst = std::max(worst, std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI);
      }
    }
    CHECK(checked > 20);
    CHECK(worst < 10.0);
  }
}

TEST_CASE("crossing-count target (--crossings): the spacing is chosen to give about that many crossings", "[field_graph]") {
  const TriangleMesh sphere = weft::makeIcosphere(4);
  for (auto method : {weft::GraphMethod::FieldAligned, weft::GraphMethod::Isotropic}) {
    weft::AutoGraphOptions opt;
    opt.method = method;
    opt.targetCrossings = 300;
    weft::AutoGraphResult r = weft::generateWeaveGraph(sphere, opt);
    CHECK(std::abs(r.stats.crossings - 300) <= 0.06 * 300);
    CHECK(r.stats.spacing > 0);
    CHECK(r.stats.spacingRounds >= 1);
    CHECK(r.stats.spacingRounds <= 3);
  }
  CHECK(weft::spacingForCrossings(sphere, weft::WeavePattern::Triaxial, 300) ==
        Approx(std::sqrt(2.0 * std::sqrt(3.0) * 4.0 * M_PI / 300)).epsilon(0.02));
}
