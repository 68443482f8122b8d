// `weft bench graph` on a data folder the test writes itself (the generated tiny torus of
// test_bench.cpp: a 6 x 6 biaxial grid on a torus): the designer graph's stats beside the
// isotropic graph's at the spacing search's result, the JSON's fields, and a bad method name.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "run_process.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Torus (major R, minor r) as an nu x nv quad grid split into triangles.
void writeTorusObj(const fs::path& path, double R, double r, int nu, int nv) {
  std::ofstream os(path);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      os << "v " << (R + r * std::cos(v)) * std::cos(u) << " " << (R + r * std::cos(v)) * std::sin(u) << " "
         << r * std::sin(v) << "\n";
    }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + ((j + nv) % nv) + 1; };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      os << "f " << id(i, j) << " " << id(i + 1, j) << " " << id(i + 1, j + 1) << "\n";
      os << "f " << id(i, j) << " " << id(i + 1, j + 1) << " " << id(i, j + 1) << "\n";
    }
}

// DIR/models.json with one model "tiny_torus" (the given extra fields merged in) and its files.
fs::path writeDataFolder(const fs::path& dir, const json& extra = json::object()) {
  fs::create_directories(dir / "tiny_torus");
  writeTorusObj(dir / "tiny_torus" / "surface.obj", 2.0, 0.8, 48, 24);
  {
    const weft::WeaveGraph g = weft::test::torusGridGraph(6);
    std::ofstream os(dir / "tiny_torus" / "graph.obj");
    for (const auto& p : g.nodes) os << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (const auto& e : g.edges) os << "l " << e[0] + 1 << " " << e[1] + 1 << "\n";
  }
  json m = {{"name", "tiny_torus"},
            {"ribbon_width", 0.3},
            {"ribbon_thickness", 0.021},
            {"variable_width", false},
            {"two_stages_only", true},
            {"feature_weights", "-1"},
            {"paper_sim_fit", 0.0042},
            {"paper_seconds", {{"stage1", 1}, {"stage2", 2}, {"stage3", nullptr}, {"total", 3}}}};
  m.update(extra);
  std::ofstream(dir / "models.json") << json{{"models", json::array({m})}}.dump(1);
  return dir;
}

weft::test::ProcResult weft_(const std::vector<std::string>& args) {
  std::vector<std::string> argv{weft::test::weftBinary()};
  argv.insert(argv.end(), args.begin(), args.end());
  weft::test::ProcOptions po;
  po.timeoutSeconds = 300;
  return weft::test::runProcess(argv, po);
}

}  // namespace

TEST_CASE("weft bench graph on a generated data folder", "[bench_graph]") {
  const fs::path dir = weft::test::tempDir("bench-graph");
  const fs::path data = writeDataFolder(dir / "data");
  const fs::path out = dir / "graph.json";
  auto r = weft_({"bench", "graph", "--data", data.string(), "--graph-methods", "isotropic", "--out", out.string()});
  INFO("stdout: " << r.out << "\nstderr: " << r.err);
  REQUIRE(r.exitCode == 0);
  CHECK(r.out.find("tiny_torus") != std::string::npos);
  const json j = json::parse(weft::test::slurpFile(out));
  CHECK(j["suite"] == "graph");
  REQUIRE(j["models"].size() == 1);
  const json& m = j["models"][0];
  CHECK(m["pattern"] == "biaxial");  // the grid's faces are squares
  const json& d = m["designer"]["stats"];
  CHECK(d["crossings"] == 36);
  CHECK(d["ribbons"] == 12);
  CHECK(d["closed_ribbons"] == 12);
  CHECK(d["singular_holes"] == 0);
  CHECK(d["crossings_per_ribbon_max"] == 6);
  REQUIRE(m["automatic"].size() == 1);
  const json& a = m["automatic"][0];
  CHECK(a["method"] == "isotropic");
  REQUIRE(a.contains("stats"));
  CHECK(a["stats"]["crossings"].get<int>() > 0);
  CHECK(a["search"]["tries"].size() >= 1);
  CHECK(fs::exists(a["graph"].get<std::string>()));

  r = weft_({"bench", "graph", "--data", data.string(), "--graph-methods", "voronoi"});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("--graph-methods") != std::string::npos);
  fs::remove_all(dir);
}
