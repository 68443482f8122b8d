// `weft demo`, the README's first command, end to end on its built-in target (no input files):
// exit 0, every promised file present and non-empty, an optimised design with a sensible fit,
// a verified cut plan, and a weaving guide with one step per ribbon. About 20 CPU-s, so [slow]
// (the Release suite runs it; the sanitizer job's fast subset does not).
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "run_process.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

TEST_CASE("weft demo: the built-in job writes a design, a verified cut plan, renders and a guide", "[slow]") {
  auto dir = weft::test::tempDir("demo");
  fs::path out = dir / "demo";
  weft::test::ProcOptions po;
  po.timeoutSeconds = 600;
  weft::test::ProcResult r = weft::test::runProcess({weft::test::weftBinary(), "demo", "--out", out.string()}, po);
  INFO("stdout: " << r.out << "\nstderr: " << r.err);
  REQUIRE(!r.timedOut);
  REQUIRE(r.exitCode == 0);
  CHECK(r.out.find("done in") != std::string::npos);
  for (const char* f : {"target.obj", "graph.obj", "design/design.json", "design/report.json", "design/convergence.csv",
                        "design/weave.obj", "fab/cutplan.pdf", "fab/fab_report.json", "fab/sheet-01.svg",
                        "fab/templates-a4.pdf", "weave.png", "weave-distance.png", "guide/guide.pdf",
                        "guide/cover.png", "guide/step-001.png"}) {
    INFO(f);
    REQUIRE(fs::is_regular_file(out / f));
    CHECK(fs::file_size(out / f) > 0);
  }
  const nlohmann::json rep = nlohmann::json::parse(weft::test::slurpFile(out / "design/report.json"));
  // all stages ran (the demo's default) and the woven ribbons fit the ellipsoid to well under 1 %
  CHECK(rep["stage1"]["ran"] == true);
  CHECK(rep["stage2"]["ran"] == true);
  CHECK(rep["stage2"]["converged"] == true);
  const double fit = rep["sim_fit"].get<double>();
  CHECK(std::isfinite(fit));
  CHECK(fit > 0);
  CHECK(fit < 0.01);
  CHECK(rep["separating_crossings"].get<int>() == 0);
  const nlohmann::json fab = nlohmann::json::parse(weft::test::slurpFile(out / "fab/fab_report.json"));
  CHECK(fab["status"] == "ok");
  CHECK(fab["verification"]["exact"] == true);
  CHECK(fab["verification"]["overlaps"] == 0);
  CHECK(fab["verification"]["off_sheet"] == 0);
  CHECK(fab["verification"]["non_simple"] == 0);
  CHECK(fab["piece_count"].get<int>() > 0);
  // one guide step per ribbon
  const int ribbons = rep["ribbons"].get<int>();
  REQUIRE(ribbons > 0);
  char last[32];
  std::snprintf(last, sizeof last, "guide/step-%03d.png", ribbons);
  CHECK(fs::is_regular_file(out / last));
  std::snprintf(last, sizeof last, "guide/step-%03d.png", ribbons + 1);
  CHECK(!fs::exists(out / last));
  fs::remove_all(dir);
}
