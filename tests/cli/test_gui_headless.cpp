// The desktop UI driven headless by a UI.json script (weft gui --headless --script): the same
// panels and buttons a user clicks, rendered through OSMesa. Runs the real binary.
// Checks: the session's files exist (generated target and graph, design outputs, cut plan, guide),
// screenshots are PNGs of the requested size that show a real UI (many distinct colours, not one
// flat fill), and script errors (unknown label, unknown action) exit 2 with one line naming them.
// Over/under edits: a crossing flipped by id (flip_crossing) and by a pixel click in the 3D view
// (click_view, the real mouse path through picking), the saved design's crossing type changed,
// its state is a converged equilibrium (checkDesignReload), Undo flip restores it; the live
// convergence plot received rows (with sim_fit) while the run was going (dump_state).
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>

#include <nlohmann/json.hpp>

#include "test_support.hpp"
#include "weft/design.hpp"
#include "weft/design_pipeline.hpp"

namespace fs = std::filesystem;

namespace {

struct Run {
  int code = -1;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Run runGui(const std::string& args, const fs::path& dir, int timeoutSeconds = 300) {
  fs::path out = dir / "gui-stdout.txt", err = dir / "gui-stderr.txt";
  std::string cmd = "cd " + dir.string() + " && timeout " + std::to_string(timeoutSeconds) + " " +
                    weft::test::weftBinary() + " gui --headless " + args + " >" + out.string() + " 2>" + err.string();
  int status = std::system(cmd.c_str());
  Run r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = slurp(err);
  return r;
}

// Whether this weft has the `gui` subcommand. (`weft gui --help` alone is no test: without the
// subcommand CLI11 prints the top-level help and exits 0.)
bool guiAvailable(const fs::path& dir) {
  const fs::path help = dir / "help.txt";
  std::string cmd = weft::test::weftBinary() + " --help >" + help.string() + " 2>&1";
  int status = std::system(cmd.c_str());
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return false;
  std::ifstream in(help);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str().find("\n  gui ") != std::string::npos;
}

// Distinct colours in a PNG (quantised to 5 bits per channel), and its size.
struct PngStats {
  int width = 0, height = 0;
  size_t colours = 0;
  double darkFraction = 0;  // pixels darker than the UI's panel colour (sanity: a dark theme)
};

PngStats pngStats(const fs::path& path) {
  PngStats s;
  int n = 0;
  unsigned char* data = stbi_load(path.string().c_str(), &s.width, &s.height, &n, 3);
  if (!data) return s;
  std::set<int> colours;
  size_t dark = 0, total = size_t(s.width) * s.height;
  for (size_t i = 0; i < total; ++i) {
    const unsigned char* p = data + 3 * i;
    colours.insert((p[0] >> 3) << 10 | (p[1] >> 3) << 5 | (p[2] >> 3));
    if (p[0] + p[1] + p[2] < 3 * 60) ++dark;
  }
  stbi_image_free(data);
  s.colours = colours.size();
  s.darkFraction = total ? double(dark) / total : 0;
  return s;
}

void writeText(const fs::path& p, const std::string& text) {
  std::ofstream os(p);
  os << text;
}

nlohmann::json readJson(const fs::path& p) { return nlohmann::json::parse(slurp(p)); }

int countLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST_CASE("weft gui --headless: scripted session on the built-in target") {
  auto dir = weft::test::tempDir("gui");
  if (!guiAvailable(dir)) {
    WARN("skipped: this weft was built without the GUI (WEFT_BUILD_GUI=OFF)");
    return;
  }
  fs::path out = dir / "session";
  writeText(dir / "ui.json", R"({"actions": [
    {"action": "output", "path": ")" + out.string() + R"("},
    {"action": "click", "label": "Use built-in target"},
    {"action": "wait", "until": "idle", "timeout_s": 60},
    {"action": "set", "label": "Spacing", "value": 0.7},
    {"action": "click", "label": "Generate graph"},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "set", "label": "Stages", "value": "1"},
    {"action": "set", "label": "Resolution", "value": 5},
    {"action": "set", "label": "Stage III", "value": "Penalty, as the authors"},
    {"action": "set", "label": "Feature crossings", "value": "0, 2"},
    {"action": "set", "label": "Feature weight", "value": 40},
    {"action": "click", "label": "Run design"},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "set", "label": "Colour", "value": "Distance"},
    {"action": "screenshot", "path": ")" + (dir / "designed.png").string() + R"("},
    {"action": "click", "label": "Export cut plan"},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "click", "label": "Export guide"},
    {"action": "wait", "until": "idle", "timeout_s": 240}
  ]})");
  Run r = runGui("--script ui.json --size 1280x800 --screenshot " + (dir / "final.png").string(), dir);
  INFO(r.err);
  REQUIRE(r.code == 0);
  for (const char* f : {"target.obj", "graph.obj", "design/design.json", "design/report.json",
                        "design/convergence.csv", "fab/cutplan.pdf", "fab/fab_report.json", "fab/sheet-01.svg",
                        "fab/templates-a4.pdf", "guide/guide.pdf", "guide/step-001.png"}) {
    INFO(f);
    CHECK(fs::is_regular_file(out / f));
    CHECK(fs::file_size(out / f) > 0);
  }
  // the run really ran stage I (the report says so), not just the topology preview
  std::string report = slurp(out / "design/report.json");
  CHECK(report.find("\"last_stage\": \"stage1\"") != std::string::npos);
  // the stage-III method and the feature crossings set in the panel reached the run
  nlohmann::json params = readJson(out / "design/design.json")["parameters"];
  CHECK(params["stage3_method"] == "penalty");
  CHECK(params["feature_crossings"] == nlohmann::json::array({0, 2}));
  CHECK(params["feature_multiplier"].get<double>() == 40.0);
  for (const char* png : {"designed.png", "final.png"}) {
    INFO(png);
    PngStats s = pngStats(dir / png);
    CHECK(s.width == 1280);
    CHECK(s.height == 800);
    CHECK(s.colours > 200);        // a real picture: text, widgets, the shaded 3D view
    CHECK(s.darkFraction > 0.2);   // the dark UI around the view...
    CHECK(s.darkFraction < 0.95);  // ...and a light viewport with the model
  }
  fs::remove_all(dir);
}

TEST_CASE("weft gui --headless: sphere_1 loaded at low resolution, topology run, screenshot") {
  WEFT_REQUIRE_REFERENCE(ref);
  auto dir = weft::test::tempDir("gui-sphere");
  if (!guiAvailable(dir)) {
    WARN("skipped: this weft was built without the GUI (WEFT_BUILD_GUI=OFF)");
    return;
  }
  fs::path model = ref / "sphere_1";
  writeText(dir / "ui.json", R"({"actions": [
    {"action": "output", "path": ")" + (dir / "out").string() + R"("},
    {"action": "load", "target": ")" + (model / "surface.obj").string() + R"(", "graph": ")" +
                                 (model / "graph.obj").string() + R"("},
    {"action": "wait", "until": "idle", "timeout_s": 60},
    {"action": "set", "label": "Resolution", "value": 5},
    {"action": "set", "label": "Stages", "value": "none"},
    {"action": "click", "label": "Run design"},
    {"action": "wait", "until": "idle", "timeout_s": 60},
    {"action": "set", "label": "Labels", "value": true},
    {"action": "screenshot", "path": ")" + (dir / "sphere.png").string() + R"("},
    {"action": "set", "label": "Accuracy", "value": 0.002},
    {"action": "click", "label": "Run design"},
    {"action": "wait", "until": "idle", "timeout_s": 60}
  ]})");
  Run r = runGui("--script ui.json --size 1024x700", dir);
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(fs::is_regular_file(dir / "out/design/design.json"));
  std::string report = slurp(dir / "out/design/report.json");
  CHECK(report.find("\"crossings\": 90") != std::string::npos);  // models.json: sphere_1 has 90
  // the second run: editing the accuracy switched the resolution back to the automatic choice
  CHECK(report.find("\"resolution_choice\"") != std::string::npos);
  CHECK(report.find("\"accuracy\": 0.002") != std::string::npos);
  PngStats s = pngStats(dir / "sphere.png");
  CHECK(s.width == 1024);
  CHECK(s.colours > 200);
  fs::remove_all(dir);
}

TEST_CASE("weft gui --headless: Cancel stops a running design without freezing the UI") {
  WEFT_REQUIRE_REFERENCE(ref);
  auto dir = weft::test::tempDir("gui-cancel");
  if (!guiAvailable(dir)) {
    WARN("skipped: this weft was built without the GUI (WEFT_BUILD_GUI=OFF)");
    return;
  }
  fs::path model = ref / "sphere_1";
  // stages 1,2 at resolution 20 take over a minute uncancelled (40 s at resolution 12); the UI keeps drawing frames (the
  // screenshots between the clicks) while the worker runs, and Cancel ends it within seconds
  writeText(dir / "ui.json", R"({"actions": [
    {"action": "output", "path": ")" + (dir / "out").string() + R"("},
    {"action": "load", "target": ")" + (model / "surface.obj").string() + R"(", "graph": ")" +
                                 (model / "graph.obj").string() + R"("},
    {"action": "set", "label": "Stages", "value": "1,2"},
    {"action": "set", "label": "Resolution", "value": 20},
    {"action": "click", "label": "Run design"},
    {"action": "screenshot", "path": ")" + (dir / "running.png").string() + R"("},
    {"action": "click", "label": "Cancel"},
    {"action": "wait", "until": "idle", "timeout_s": 60}
  ]})");
  auto t0 = std::chrono::steady_clock::now();
  Run r = runGui("--script ui.json --size 1024x700", dir);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(seconds < 20);
  CHECK(pngStats(dir / "running.png").colours > 200);
  fs::remove_all(dir);
}

TEST_CASE("weft gui --headless: script errors exit 2 naming the label or action") {
  auto dir = weft::test::tempDir("gui-errors");
  if (!guiAvailable(dir)) {
    WARN("skipped: this weft was built without the GUI (WEFT_BUILD_GUI=OFF)");
    return;
  }
  struct Case {
    const char* name;
    std::string script, expect;
  };
  std::vector<Case> cases = {
      {"unknown click label", R"({"actions": [{"action": "click", "label": "Launch rockets"}]})", "Launch rockets"},
      {"unknown set label", R"({"actions": [{"action": "set", "label": "Warp factor", "value": 9}]})", "Warp factor"},
      {"unknown action", R"({"actions": [{"action": "dance"}]})", "dance"},
      {"bad value", R"({"actions": [{"action": "set", "label": "Resolution", "value": "many"}]})", "Resolution"},
      {"not json", "{actions: [", "not valid JSON"},
      {"flip without a design", R"({"actions": [{"action": "flip_crossing", "id": 0}]})", "no design loaded"},
      {"click on nothing", R"({"actions": [{"action": "click_view", "x": 900, "y": 400}]})", "no crossing under pixel"},
      {"bad crossing id", R"({"actions": [{"action": "flip_crossing", "id": "first"}]})", "flip_crossing"},
  };
  for (const auto& c : cases) {
    INFO(c.name);
    writeText(dir / "bad.json", c.script);
    Run r = runGui("--script bad.json", dir, 60);
    CHECK(r.code == 2);
    CHECK(countLines(r.err) == 1);
    CHECK(r.err.find(c.expect) != std::string::npos);
    CHECK(r.err.find("bad.json") != std::string::npos);
  }
  fs::remove_all(dir);
}

TEST_CASE("weft gui --headless: flip crossings by id and by clicking the 3D view, undo, live plot") {
  auto dir = weft::test::tempDir("gui-flip");
  if (!guiAvailable(dir)) {
    WARN("skipped: this weft was built without the GUI (WEFT_BUILD_GUI=OFF)");
    return;
  }
  fs::path out = dir / "session";
  const std::string design = (out / "design/design.json").string();
  // 1. a small optimised design (built-in ellipsoid, stage I at resolution 5), then crossing 3 by id
  writeText(dir / "run.json", R"({"actions": [
    {"action": "output", "path": ")" + out.string() + R"("},
    {"action": "click", "label": "Use built-in target"},
    {"action": "wait", "until": "idle", "timeout_s": 60},
    {"action": "set", "label": "Spacing", "value": 0.7},
    {"action": "click", "label": "Generate graph"},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "set", "label": "Stages", "value": "1"},
    {"action": "set", "label": "Resolution", "value": 5},
    {"action": "click", "label": "Run design"},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "dump_state", "path": ")" + (dir / "st1.json").string() + R"("},
    {"action": "flip_crossing", "id": 3},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "dump_state", "path": ")" + (dir / "st2.json").string() + R"("}
  ]})");
  Run r = runGui("--script run.json --size 1280x800", dir);
  INFO(r.err);
  REQUIRE(r.code == 0);
  nlohmann::json st1 = readJson(dir / "st1.json"), st2 = readJson(dir / "st2.json");
  // the live plot got the pipeline's rows during the run, sim_fit among them
  CHECK(st1["plot"]["live_rows"].get<int>() > 0);
  CHECK(st1["plot"]["live_frames"].get<int>() > 0);
  CHECK(st1["plot"]["rows"].get<int>() == st1["plot"]["live_rows"].get<int>());
  CHECK(st1["plot"]["sim_fit_points"].get<int>() > 0);
  REQUIRE(st1["design"]["editable"].get<bool>());
  const int t1 = st1["design"]["crossing_types"][3], t2 = st2["design"]["crossing_types"][3];
  CHECK(t1 != 0);
  CHECK(t2 == -t1);
  CHECK(st2["last_flip"]["crossings"] == nlohmann::json::array({3}));
  CHECK(st2["last_flip"]["converged"].get<bool>());
  CHECK(st2["last_flip"]["sim_fit"].get<double>() > 0);
  CHECK(st2["undo_available"].get<bool>());
  {
    weft::Design d = weft::loadDesign(design);
    CHECK(d.crossings[3].type == t2);
    // the ribbons' over flags follow the new type
    for (const auto& rb : d.ribbons)
      for (const auto& ref : rb.crossings)
        if (ref.crossing == 3 && d.crossings[3].ribbonA != d.crossings[3].ribbonB)
          CHECK(ref.over == ((rb.id == d.crossings[3].ribbonA) == (t2 > 0)));
    weft::ReloadCheck rc = weft::checkDesignReload(d);  // the saved state is the re-solved equilibrium
    CHECK(rc.converged);
    CHECK(rc.maxPointDeviation < 1e-6);
  }

  // 2. a click in the 3D view: the crossing projected farthest from all others (pickable = visible)
  int pick = -1;
  double px = 0, py = 0, bestGap = 0;
  const auto& cs = st2["view"]["crossings"];
  for (const auto& c : cs) {
    if (!c["pickable"].get<bool>() || c["id"] == 3) continue;
    double gap = 1e9;
    for (const auto& o : cs)
      if (o["id"] != c["id"])
        gap = std::min(gap, std::hypot(o["x"].get<double>() - c["x"].get<double>(), o["y"].get<double>() - c["y"].get<double>()));
    if (gap > bestGap) bestGap = gap, pick = c["id"], px = c["x"], py = c["y"];
  }
  REQUIRE(pick >= 0);
  REQUIRE(bestGap > 20);  // a click 3 px off can only mean this crossing
  writeText(dir / "click.json", R"({"actions": [
    {"action": "output", "path": ")" + out.string() + R"("},
    {"action": "load_design", "path": ")" + design + R"("},
    {"action": "wait", "until": "idle", "timeout_s": 60},
    {"action": "click_view", "x": )" + std::to_string(px + 3) + R"(, "y": )" + std::to_string(py - 2) + R"(},
    {"action": "wait", "until": "idle", "timeout_s": 120},
    {"action": "dump_state", "path": ")" + (dir / "st3.json").string() + R"("},
    {"action": "screenshot", "path": ")" + (dir / "clicked.png").string() + R"("},
    {"action": "click", "label": "Undo flip"},
    {"action": "wait", "until": "idle", "timeout_s": 60},
    {"action": "dump_state", "path": ")" + (dir / "st4.json").string() + R"("}
  ]})");
  r = runGui("--script click.json --size 1280x800", dir);
  INFO(r.err);
  REQUIRE(r.code == 0);
  nlohmann::json st3 = readJson(dir / "st3.json"), st4 = readJson(dir / "st4.json");
  CHECK(st3["selected_crossing"] == pick);
  CHECK(st3["last_flip"]["crossings"] == nlohmann::json::array({pick}));
  CHECK(st3["last_flip"]["converged"].get<bool>());
  CHECK(st3["design"]["crossing_types"][pick] == -st2["design"]["crossing_types"][pick].get<int>());
  CHECK(st3["design"]["crossing_types"][3] == t2);  // the earlier flip stays
  PngStats s = pngStats(dir / "clicked.png");
  CHECK(s.width == 1280);
  CHECK(s.colours > 200);
  // undo: the state before the click, on screen and on disk
  CHECK(st4["design"]["crossing_types"] == st2["design"]["crossing_types"]);
  CHECK_FALSE(st4["undo_available"].get<bool>());
  CHECK(weft::loadDesign(design).crossings[pick].type == st2["design"]["crossing_types"][pick].get<int>());
  fs::remove_all(dir);
}
