// Issue 5 targets on real designs: topology designs (stage I input, `--stages none`) of sphere_1,
// regular_torus_1 and kleinbottle_projected_1 from ../shared/data/reference, fabricated on a
// 1000x610 and a 300x200 bed: zero overlaps, zero pieces off the sheet, no self-intersecting
// piece (checked exactly), total ribbon length preserved, within the 60 s budget. Also goes
// through design.json (saveDesign/loadDesign) as the CLI does.
#include <catch2/catch.hpp>

#include "fab_checks.hpp"
#include "test_support.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/fab/fab.hpp"

#include <map>

TEST_CASE("reference designs nest without overlaps on both beds", "[fab][reference]") {
  WEFT_REQUIRE_REFERENCE(ref);
  for (const char* model : {"sphere_1", "regular_torus_1", "kleinbottle_projected_1"}) {
    weft::DesignOptions dopt;
    dopt.targetPath = (ref / model / "surface.obj").string();
    dopt.graphPath = (ref / model / "graph.obj").string();
    dopt.stages = {"none"};
    dopt.threads = 1;
    weft::DesignRun run = weft::runDesign(dopt, nullptr);
    auto dir = weft::test::tempDir(std::string("fab-ref-") + model);
    weft::saveDesign(run.design, (dir / "design.json").string());
    weft::Design d = weft::loadDesign((dir / "design.json").string());
    REQUIRE(d.ribbons.size() == run.design.ribbons.size());
    for (auto bed : {std::pair<double, double>{1000, 610}, {300, 200}}) {
      INFO(model << " on " << bed.first << "x" << bed.second);
      weft::fab::FabOptions o;
      o.bedWidth = bed.first;
      o.bedHeight = bed.second;
      weft::fab::FabResult r = weft::fab::runFab(d, o);
      weft::test::checkLayout(d, o, r, /*thorough=*/false);
      CHECK_FALSE(r.budgetExceeded);
      // legible labels: as drawn (cairo's glyph boxes), no text meets another text, a hole, a
      // scored line or the cut line; labels that found no room are counted, and few
      std::vector<const weft::fab::Piece*> all;
      for (const auto& p : r.pieces) all.push_back(&p);
      const weft::fab::LabelCollisions lc = weft::fab::countLabelCollisions(all);
      INFO(lc.labels << " labels, " << r.labelsShrunk << " shrunk, " << r.labelsUnplaced << " unplaced");
      CHECK(lc.labels > 0);
      CHECK(lc.withLabel == 0);
      CHECK(lc.withMark == 0);
      CHECK(lc.withCut == 0);
      CHECK(r.labelsUnplaced <= 0.05 * lc.labels);
      if (bed.first == 1000) CHECK(r.utilisationUsed > 0.0);
    }
  }
}

TEST_CASE("reference design: over/under letters match the crossing types", "[fab][reference]") {
  WEFT_REQUIRE_REFERENCE(ref);
  weft::DesignOptions dopt;
  dopt.targetPath = (ref / "sphere_1" / "surface.obj").string();
  dopt.graphPath = (ref / "sphere_1" / "graph.obj").string();
  dopt.stages = {"none"};
  dopt.threads = 1;
  weft::DesignRun run = weft::runDesign(dopt, nullptr);
  const weft::Design& d = run.design;
  weft::fab::FabOptions o;
  weft::fab::FabResult r = weft::fab::runFab(d, o);
  weft::test::checkLayout(d, o, r, /*thorough=*/false);
  CHECK(r.normalsPointOutside);  // a sphere's crossing normals point outward
  // per crossing: which ribbons got a filled (over) and a hollow (under) symbol
  std::map<int, std::vector<std::pair<int, bool>>> byCrossing;
  size_t total = 0;
  for (const weft::fab::Piece& p : r.pieces)
    for (const weft::fab::Mark& m : p.marks)
      if (m.shape == weft::fab::Mark::Shape::Text && m.crossing >= 0 && (m.text == "O" || m.text == "U")) {
        byCrossing[m.crossing].push_back({d.ribbons[p.ribbon].id, m.text == "O"});
        ++total;
      }
  size_t refs = 0;
  for (const auto& rb : d.ribbons) refs += rb.crossings.size();
  CHECK(total == refs);
  CHECK(byCrossing.size() == d.crossings.size());
  for (const weft::DesignCrossing& c : d.crossings) {
    INFO("crossing " << c.id << " type " << c.type);
    const auto& v = byCrossing[c.id];
    REQUIRE(v.size() == 2);
    CHECK(v[0].second != v[1].second);  // one over, one under
    const int overRibbon = c.type > 0 ? c.ribbonA : c.ribbonB;
    for (const auto& [ribbon, filled] : v)
      if (c.ribbonA != c.ribbonB) CHECK(filled == (ribbon == overRibbon));
  }
}
