// Ribbon tracing, orientation, crossing frames and over/under alternation, on generated grids
// and on the 8 reference models (counts must equal models.json).
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/errors.hpp"
#include "weft/ribbon_network.hpp"

using namespace weft;

namespace {

// Structural invariants every network must satisfy.
void checkInvariants(const RibbonNetwork& net, bool orientable) {
  const auto& segs = net.segments();
  std::vector<int> seen(segs.size(), 0);
  for (size_t r = 0; r < net.ribbons().size(); ++r) {
    const Ribbon& rib = net.ribbons()[r];
    REQUIRE(!rib.segments.empty());
    for (size_t k = 0; k < rib.segments.size(); ++k) {
      const auto& s = segs[rib.segments[k]];
      ++seen[rib.segments[k]];
      CHECK(s.ribbon == (int)r);
      CHECK(s.indexInRibbon == (int)k);
      if (k + 1 < rib.segments.size()) CHECK(s.endNode == segs[rib.segments[k + 1]].startNode);
    }
    if (rib.closed) CHECK(segs[rib.segments.back()].endNode == segs[rib.segments.front()].startNode);
  }
  for (int c : seen) CHECK(c == 1);
  for (size_t c = 0; c < net.crossings().size(); ++c) {
    const Crossing& x = net.crossings()[c];
    CHECK(std::abs(x.normal.norm() - 1) < 1e-12);
    CHECK(x.tangent[kLabelA].cross(x.tangent[kLabelB]).dot(x.normal) >= -1e-12);
    for (int k = 0; k < 2; ++k) {
      if (x.incoming[k] >= 0) {
        CHECK(segs[x.incoming[k]].endCrossing == (int)c);
        CHECK(segs[x.incoming[k]].endLabel == k);
      }
      if (x.outgoing[k] >= 0) {
        CHECK(segs[x.outgoing[k]].startCrossing == (int)c);
        CHECK(segs[x.outgoing[k]].startLabel == k);
      }
    }
  }
  // Neighbouring crossing normals agree (orientable weaves).
  if (orientable)
    for (auto& s : segs)
      if (s.startCrossing >= 0 && s.endCrossing >= 0)
        CHECK(net.crossings()[s.startCrossing].normal.dot(net.crossings()[s.endCrossing].normal) > 0);
}

// The alternation property, checked geometrically: between consecutive crossings joined by a
// segment (and not listed as a conflict), the ribbon's offset vectors point to opposite sides.
int countNonAlternating(const RibbonNetwork& net) {
  int bad = 0;
  for (auto& s : net.segments()) {
    if (s.startCrossing < 0 || s.endCrossing < 0) continue;
    const Crossing& u = net.crossings()[s.startCrossing];
    const Crossing& v = net.crossings()[s.endCrossing];
    Eigen::Vector3d hu = u.offsetSign(s.startLabel) * u.normal, hv = v.offsetSign(s.endLabel) * v.normal;
    if (hu.dot(hv) >= 0) ++bad;
  }
  return bad;
}

}  // namespace

TEST_CASE("planar grid: open ribbons, boundary crossings of valence 2 and 3") {
  for (int m : {2, 3, 5}) {
    WeaveGraph g = weft::test::planarGridGraph(m);
    validateAndMergeGraph(g, "grid");
    RibbonNetwork net = RibbonNetwork::build(g);
    auto st = net.stats(20);
    CHECK(st.crossings == (m + 1) * (m + 1));
    CHECK(st.ribbons == 2 * (m + 1));
    CHECK(st.openRibbons == 2 * (m + 1));
    CHECK(st.segments == 2 * m * (m + 1));
    CHECK(st.valenceHistogram[2] == 4);
    CHECK(st.valenceHistogram[3] == 4 * (m - 1));
    CHECK(st.simDofs == 69LL * st.segments + 9LL * st.crossings);
    CHECK(st.designDofs == 20LL * st.segments);
    for (auto& r : net.ribbons()) CHECK((int)r.segments.size() == m);
    checkInvariants(net, true);
    CHECK(net.conflicts().empty());
    CHECK(countNonAlternating(net) == 0);
  }
}

TEST_CASE("torus grid: closed ribbons; odd loops report alternation conflicts with crossing ids") {
  {
    WeaveGraph g = weft::test::torusGridGraph(6);
    validateAndMergeGraph(g, "torus");
    RibbonNetwork net = RibbonNetwork::build(g);
    CHECK(net.ribbons().size() == 12);
    for (auto& r : net.ribbons()) CHECK(r.closed);
    checkInvariants(net, true);
    CHECK(net.conflicts().empty());
    CHECK(countNonAlternating(net) == 0);
  }
  {
    WeaveGraph g = weft::test::torusGridGraph(5);
    validateAndMergeGraph(g, "torus");
    RibbonNetwork net = RibbonNetwork::build(g);
    REQUIRE(!net.conflicts().empty());
    // Exactly the listed segments fail to alternate.
    CHECK(countNonAlternating(net) == (int)net.conflicts().size());
    for (auto& c : net.conflicts()) {
      CHECK(c.crossing0 >= 0);
      CHECK(c.crossing1 >= 0);
      CHECK(net.segments()[c.segment].startCrossing == c.crossing0);
    }
  }
}

TEST_CASE("free ribbon ends: valence-1 nodes have no crossing and change the DoF count") {
  WeaveGraph g = weft::test::planarGridGraph(2);
  // a tail hanging off corner node 0
  g.nodes.emplace_back(-1.0, 0.0, 0.0);
  g.edges.push_back({0, (int)g.nodes.size() - 1});
  validateAndMergeGraph(g, "tail");
  RibbonNetwork net = RibbonNetwork::build(g);
  CHECK(net.crossingOfNode((int)g.nodes.size() - 1) == -1);
  long long expected = 9LL * (long long)net.crossings().size();
  for (auto& s : net.segments()) expected += (s.startCrossing >= 0 && s.endCrossing >= 0) ? 69 : 76;
  CHECK(net.simDofs(20) == expected);
  checkInvariants(net, true);
}

TEST_CASE("reference models: counts equal the paper's, over/under alternates everywhere") {
  WEFT_REQUIRE_REFERENCE(dir);
  nlohmann::json models;
  std::ifstream(dir / "models.json") >> models;
  REQUIRE(models["models"].size() == 8);
  for (auto& m : models["models"]) {
    std::string name = m["name"];
    INFO(name);
    WeaveGraph g = readGraphObj((dir / name / "graph.obj").string());
    RibbonNetwork net = RibbonNetwork::build(g);
    auto st = net.stats(20);
    CHECK(st.crossings == m["crossings"].get<int>());
    CHECK(st.ribbons == m["ribbons"].get<int>());
    CHECK(st.simDofs == m["sim_dofs"].get<long long>());
    CHECK(st.designDofs == m["design_dofs"].get<long long>());
    // The Klein bottle is non-orientable: its crossing normals cannot all agree.
    checkInvariants(net, name.find("klein") == std::string::npos);
    CHECK(net.conflicts().empty());
    CHECK(countNonAlternating(net) == 0);
    // Flipping one crossing breaks alternation on its segments, and recheck finds exactly those.
    net.crossings()[0].type = net.crossings()[0].type == CrossingType::AOverB ? CrossingType::BOverA : CrossingType::AOverB;
    net.recheckAlternation();
    CHECK(!net.conflicts().empty());
    CHECK(countNonAlternating(net) == (int)net.conflicts().size());
  }
}
