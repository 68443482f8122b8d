// Weaving guide tests: the step order's invariants, the written files (one PNG per ribbon, PDF
// pages = steps + cover), fab_report.json pick-up, and the weft render/guide commands end to end.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "test_designs.hpp"
#include "test_support.hpp"
#include "weft/render/design_scene.hpp"
#include "weft/render/gl_backend.hpp"
#include "weft/render/guide.hpp"

namespace {

weft::render::Renderer& guideRenderer() {
  static std::unique_ptr<weft::render::GlBackend> backend = weft::render::createHeadlessBackend();
  static weft::render::Renderer renderer(*backend);
  return renderer;
}

int pdfPageCount(const std::filesystem::path& pdf) {
  std::ifstream in(pdf, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  std::regex page("/Type\\s*/Page[^s]");
  return static_cast<int>(std::distance(std::sregex_iterator(text.begin(), text.end(), page), std::sregex_iterator()));
}

}  // namespace

TEST_CASE("guide order: every ribbon once, each step crossing the placed ones", "[guide]") {
  weft::Design d = weft::test::wovenGrid(4);
  auto plan = weft::render::planGuide(d);
  REQUIRE(plan.steps.size() == d.ribbons.size());
  std::set<int> seen;
  int newTotal = 0;
  for (size_t s = 0; s < plan.steps.size(); ++s) {
    const auto& step = plan.steps[s];
    CHECK(seen.insert(step.ribbon).second);
    CHECK(step.crossings.size() == d.ribbons[step.ribbon].crossings.size());
    if (s > 0) CHECK(step.newCrossings() > 0);  // the grid is connected
    for (const auto& c : step.crossings) CHECK(c.withPlaced == (seen.count(c.other) > 0 && c.other != step.ribbon));
    newTotal += step.newCrossings();
  }
  // Each crossing becomes "new" exactly once: when its second ribbon is placed.
  CHECK(newTotal == static_cast<int>(d.crossings.size()));
  // The first two ribbons cross; the greedy rule picks the most-crossing ribbon at every step.
  auto counts = weft::render::crossingCounts(d);
  CHECK(counts[plan.steps[0].ribbon][plan.steps[1].ribbon] > 0);
  for (size_t s = 2; s < plan.steps.size(); ++s) {
    auto withPlaced = [&](int r) {
      int n = 0;
      for (size_t q = 0; q < s; ++q) n += counts[r][plan.steps[q].ribbon];
      return n;
    };
    int chosen = withPlaced(plan.steps[s].ribbon);
    for (size_t later = s + 1; later < plan.steps.size(); ++later) CHECK(withPlaced(plan.steps[later].ribbon) <= chosen);
  }
  // Over/under: the grid's normals are all +Z, so the crossings' centroid test cannot tell the
  // outside; whichever it says, "outside" follows the over flag consistently.
  for (const auto& step : plan.steps)
    for (const auto& c : step.crossings) CHECK(c.outside == (c.over == plan.normalsPointOutside));
}

TEST_CASE("guide writes one image per ribbon and a PDF with a page per step plus the cover", "[guide]") {
  weft::Design d = weft::test::wovenGrid(3);
  auto dir = weft::test::tempDir("guide");
  // A fab report beside the design: the guide lists its pieces.
  std::ofstream(dir / "fab_report.json")
      << R"({"pieces": [{"ribbon": 0, "label": "R1", "part": 1, "parts": 2, "length_mm": 210, "sheet": 1},
                       {"ribbon": 0, "label": "R1", "part": 2, "parts": 2, "length_mm": 200, "sheet": 2}]})";
  weft::render::GuideOptions opt;
  opt.outDir = (dir / "guide").string();
  opt.designPath = (dir / "design.json").string();
  opt.width = 480;
  opt.height = 360;
  auto res = weft::render::writeGuide(guideRenderer(), d, opt);
  CHECK(res.fabReportFound);
  REQUIRE(res.plan.steps.size() == 6);
  for (int s = 1; s <= 6; ++s) {
    char name[32];
    std::snprintf(name, sizeof name, "step-%03d.png", s);
    CHECK(std::filesystem::file_size(dir / "guide" / name) > 1000);
  }
  CHECK_FALSE(std::filesystem::exists(dir / "guide" / "step-007.png"));
  CHECK(res.pdfPages == 7);
  CHECK(pdfPageCount(dir / "guide" / "guide.pdf") == 7);
  // No stray temporary files.
  for (const auto& e : std::filesystem::directory_iterator(dir / "guide"))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_CASE("weft render and weft guide run headless from a design file", "[guide][cli]") {
  weft::Design d = weft::test::wovenGrid(3);
  auto dir = weft::test::tempDir("render-cli");
  weft::saveDesign(d, (dir / "design.json").string());
  std::string w = weft::test::weftBinary();
  std::string base = "env -u DISPLAY " + w + " ";
  std::string quiet = " > " + (dir / "log.txt").string() + " 2>&1";
  CHECK(std::system((base + "render " + (dir / "design.json").string() + " --out " + (dir / "a.png").string() +
                     " --image 320x200 --view top" + quiet).c_str()) == 0);
  CHECK(std::filesystem::file_size(dir / "a.png") > 1000);
  CHECK(std::system((base + "render " + (dir / "design.json").string() + " --out " + (dir / "t.png").string() +
                     " --image 160x120 --turntable 3" + quiet).c_str()) == 0);
  CHECK(std::filesystem::exists(dir / "t-002.png"));
  // Bad input: exit code 2.
  CHECK(WEXITSTATUS(std::system((base + "render " + (dir / "design.json").string() + " --out " +
                                 (dir / "b.png").string() + " --color rainbow" + quiet).c_str())) == 2);
  CHECK(WEXITSTATUS(std::system((base + "render " + (dir / "design.json").string() + " --out " +
                                 (dir / "b.png").string() + " --image 0x10" + quiet).c_str())) == 2);
  CHECK(WEXITSTATUS(std::system((base + "render " + (dir / "missing.json").string() + " --out " +
                                 (dir / "b.png").string() + quiet).c_str())) == 2);
  CHECK_FALSE(std::filesystem::exists(dir / "b.png"));
  CHECK(std::system((base + "guide " + (dir / "design.json").string() + " --out " + (dir / "g").string() +
                     " --image 320x240" + quiet).c_str()) == 0);
  CHECK(std::filesystem::exists(dir / "g" / "step-006.png"));
  CHECK(std::filesystem::exists(dir / "g" / "guide.pdf"));
  std::filesystem::remove_all(dir);
}
