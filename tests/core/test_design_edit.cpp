// Over/under edits of an optimised design (weft/design_edit.hpp, the UI's click-to-flip) on a
// small woven cap: a flip changes the crossing's type and the ribbons' over flags, the re-solved
// state is a converged equilibrium that reloads exactly, flipping back restores the original
// equilibrium, --init keeps the edited over/under, greedy flipping never increases the total
// separation, and bad requests are input errors.
#include <catch2/catch.hpp>
#include <filesystem>

#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/design_edit.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"

namespace fs = std::filesystem;

namespace {
weft::DesignOptions capOptions(const fs::path& dir) {
  weft::WeaveGraph g = weft::test::planarGridGraph(3, 0.35);
  for (auto& p : g.nodes) p = Eigen::Vector3d(p.x() - 0.525, p.y() - 0.525, 1.0).normalized();
  weft::validateAndMergeGraph(g, "cap");
  weft::writeGraphObj(g, (dir / "graph.obj").string());
  weft::writeSurfaceObj(weft::makeIcosphere(4), (dir / "target.obj").string());
  weft::DesignOptions o;
  o.targetPath = (dir / "target.obj").string();
  o.graphPath = (dir / "graph.obj").string();
  o.resolution = 6;
  o.stages = {"1"};
  o.threads = 1;
  return o;
}

double maxPointDistance(const weft::Design& a, const weft::Design& b) {
  double m = 0;
  for (size_t r = 0; r < a.ribbons.size(); ++r)
    for (size_t k = 0; k < a.ribbons[r].points.size(); ++k)
      m = std::max(m, (a.ribbons[r].points[k] - b.ribbons[r].points[k]).norm());
  return m;
}

double totalSeparation(const weft::Design& d) {
  double s = 0;
  for (const auto& c : d.crossings) s += std::max(0.0, c.separationForce);
  return s;
}
}  // namespace

TEST_CASE("design edit: flip a crossing, re-solve, reload, flip back, --init keeps it") {
  auto dir = weft::test::tempDir("design-edit");
  weft::DesignOptions o = capOptions(dir);
  weft::DesignRun run = weft::runDesign(o, nullptr);
  REQUIRE(run.stage1.converged);
  const weft::Design& d0 = run.design;
  REQUIRE(weft::designIsEditable(d0));
  weft::DesignEditInputs in;
  in.graphPath = o.graphPath;
  in.target = run.target;
  in.threads = 1;
  const int c = 5;
  REQUIRE(c < (int)d0.crossings.size());
  const int t0 = d0.crossings[c].type;
  REQUIRE(t0 != 0);

  weft::CrossingEditResult e = weft::flipCrossingsAndSolve(d0, {c}, in, nullptr);
  CHECK(e.converged);
  CHECK(e.flipped == std::vector<int>{c});
  CHECK(e.design.crossings[c].type == -t0);
  for (size_t k = 0; k < d0.crossings.size(); ++k)
    if ((int)k != c) CHECK(e.design.crossings[k].type == d0.crossings[k].type);
  // the ribbons' over flags follow the type (A over B: ribbon A is over)
  int refs = 0;
  for (const auto& rb : e.design.ribbons)
    for (const auto& ref : rb.crossings)
      if (ref.crossing == c) {
        ++refs;
        CHECK(ref.over == ((rb.id == e.design.crossings[c].ribbonA) == (-t0 > 0)));
      }
  CHECK(refs == 2);
  // the configuration really moved (the ribbons swapped sides) and the fit was re-measured
  CHECK(maxPointDistance(d0, e.design) > 0.1 * d0.thickness);
  CHECK(std::isfinite(e.design.metrics.at("sim_fit")));
  CHECK(e.design.metrics.at("sim_fit") > 0);
  CHECK(e.design.parameters["manual_flips"] == nlohmann::json::array({c}));

  // the saved edited design is its equilibrium
  const std::string path = (dir / "edited.json").string();
  weft::saveDesign(e.design, path);
  weft::ReloadCheck rc = weft::checkDesignReload(weft::loadDesign(path));
  CHECK(rc.converged);
  CHECK(rc.gradientNorm < 1e-6);
  CHECK(rc.maxPointDeviation < 1e-6);

  // flipping back returns to the original equilibrium
  weft::CrossingEditResult back = weft::flipCrossingsAndSolve(e.design, {c}, in, nullptr);
  CHECK(back.converged);
  CHECK(back.design.crossings[c].type == t0);
  // (up to the tiny attraction term: the rebuilt model projects the target from its own start)
  CHECK(maxPointDistance(d0, back.design) < 0.01 * d0.thickness);

  // --init from the edited design keeps its over/under
  weft::DesignOptions oi = o;
  oi.initDesign = path;
  weft::DesignRun warm = weft::runDesign(oi, nullptr);
  CHECK(warm.design.crossings[c].type == -t0);

  // greedy flipping keeps only flips that lower the total separation
  weft::CrossingEditResult g = weft::flipSeparatingCrossings(d0, in, nullptr);
  CHECK(totalSeparation(g.design) <= totalSeparation(d0) + 1e-12);
  for (int f : g.flipped) CHECK(g.design.crossings[f].type == -d0.crossings[f].type);

  // bad requests
  CHECK_THROWS_AS(weft::flipCrossingsAndSolve(d0, {(int)d0.crossings.size()}, in, nullptr), weft::InputError);
  weft::Design topo = d0;
  topo.p.clear();
  topo.x.clear();
  CHECK_FALSE(weft::designIsEditable(topo));
  CHECK_THROWS_AS(weft::flipCrossingsAndSolve(topo, {c}, in, nullptr), weft::InputError);
  fs::remove_all(dir);
}
