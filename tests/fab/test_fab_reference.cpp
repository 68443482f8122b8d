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
      if (bed.first == 1000) CHECK(r.utilisationUsed > 0.0);
    }
  }
}
