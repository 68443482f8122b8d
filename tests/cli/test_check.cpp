// `weft check` and `weft compare` end to end on a small generated design: the report's stability
// and gravity fields, the mode and sag outputs, `weft render --mode 1`, the design's own weave as a
// scan, and bad options (exit 2, one line, nothing written).
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli/run_process.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

TEST_CASE("weft check and compare on a small design", "[cli][check]") {
  const auto dir = weft::test::tempDir("check");
  const std::string target = weft::test::writeText((dir / "t.obj").string(), "v -1 -1 0\nv 4 -1 0\nv 4 4 0\nv -1 4 0\nf 1 2 3 4\n");
  const std::string graph = (dir / "grid.obj").string();
  {
    weft::WeaveGraph g = weft::test::planarGridGraph(3);
    std::ofstream os(graph);
    for (auto& p : g.nodes) os << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (auto& e : g.edges) os << "l " << e[0] + 1 << " " << e[1] + 1 << "\n";
  }
  const std::string bin = weft::test::weftBinary();
  auto r = weft::test::runProcess({bin, "design", "--allow-far-graph", "--stages", "1", "--target", target, "--graph", graph, "--resolution", "6",
                                   "--threads", "1", "--out", (dir / "d").string()});
  INFO(r.err);
  REQUIRE(r.exitCode == 0);
  const std::string design = (dir / "d" / "design.json").string();
  r = weft::test::runProcess({bin, "check", design, "--json", (dir / "c.json").string(), "--mode-obj",
                              (dir / "mode.obj").string(), "--gravity", "--support", "ids:0,3,12", "--up", "z",
                              "--sag-design", (dir / "sag.json").string(), "--sag-obj", (dir / "sag.obj").string()});
  INFO(r.out << r.err);
  REQUIRE(r.exitCode == 0);
  const auto j = nlohmann::json::parse(weft::test::slurpFile(dir / "c.json"));
  CHECK(j["schema"] == "weft.check/1");
  CHECK(j["stability"]["converged"] == true);
  CHECK(j["stability"]["eigenvalues"].size() == 4);
  CHECK(j["stability"]["rigid_modes_removed"] == 6);
  CHECK(j["stability"]["verdict"].get<std::string>().size() > 0);
  CHECK(j["gravity"]["converged"] == true);
  CHECK(j["gravity"]["max_sag_mm"].get<double>() > 0);
  CHECK(j["gravity"]["support_crossings"].size() == 3);
  for (const char* f : {"mode.obj", "sag.obj", "sag.json"}) CHECK(fs::file_size(dir / f) > 100);
  r = weft::test::runProcess({bin, "render", design, "--mode", "1", "--image", "64x48", "--out", (dir / "m.png").string()});
  CHECK(r.exitCode == 0);
  CHECK(fs::exists(dir / "m.png"));
  // the design's own weave.obj as a scan (model units): registered onto itself
  r = weft::test::runProcess({bin, "compare", design, "--scan", (dir / "d" / "weave.obj").string(), "--scan-units", "model",
                              "--json", (dir / "cmp.json").string(), "--registered", (dir / "reg.ply").string()});
  INFO(r.out << r.err);
  REQUIRE(r.exitCode == 0);
  const auto cj = nlohmann::json::parse(weft::test::slurpFile(dir / "cmp.json"));
  CHECK(cj["scan_fit"].get<double>() < 1e-6);
  CHECK(cj["ribbons"].size() > 0);
  CHECK(fs::file_size(dir / "reg.ply") > 100);
  r = weft::test::runProcess({bin, "compare", design, "--scan", (dir / "d" / "weave.obj").string(), "--scan-units", "furlong",
                              "--json", (dir / "bad.json").string()});
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  // bad options: one line, exit 2, no report
  for (std::vector<std::string> bad : {std::vector<std::string>{"--gravity", "--density", "3parsecs"},
                                       std::vector<std::string>{"--gravity", "--support", "ids:999"},
                                       std::vector<std::string>{"--modes", "0"}}) {
    std::vector<std::string> argv{bin, "check", design, "--json", (dir / "bad.json").string()};
    argv.insert(argv.end(), bad.begin(), bad.end());
    r = weft::test::runProcess(argv);
    INFO(bad[1] << ": " << r.err);
    CHECK(r.exitCode == 2);
    CHECK(weft::test::countLines(r.err) == 1);
    CHECK(!fs::exists(dir / "bad.json"));
  }
}
