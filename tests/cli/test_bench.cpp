// `weft bench` on a data folder the test writes itself (models.json + <model>/{graph,surface}.obj
// in the reference layout): a 6 x 6 grid woven on a torus, resolution 5, so it needs no ../shared
// and runs in seconds. Checks the suites' contracts: the equilibrium converges and its JSON has the
// documented fields; the design suite runs the requested stages with the model's parameters and
// echoes the paper's figures; a bad models.json or an unknown model is one line and exit 2.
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

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST_CASE("weft bench equilibrium and design on a generated data folder") {
  const fs::path dir = weft::test::tempDir("bench");
  const fs::path data = writeDataFolder(dir / "data");

  const fs::path eq = dir / "eq.json";
  auto r = weft_({"bench", "equilibrium", "--data", data.string(), "--resolution", "5", "--threads", "1", "--out",
                  eq.string()});
  INFO("stdout: " << r.out << "\nstderr: " << r.err);
  REQUIRE(r.exitCode == 0);
  CHECK(r.out.find("tiny_torus") != std::string::npos);
  const json e = json::parse(weft::test::slurpFile(eq));
  CHECK(e["suite"] == "equilibrium");
  CHECK(e["resolution"] == 5);
  // the common record head (app/bench_record.cpp)
  CHECK(e["schema"] == "weft.bench/1");
  CHECK(!e["commit"].get<std::string>().empty());
  CHECK(e["date"].get<std::string>().size() == 20);  // 2026-12-24T16:30:00Z
  CHECK(e["machine"]["cores"].get<int>() >= 1);
  CHECK(e["machine"].contains("cpu_model"));
  CHECK(e["machine"]["load_average"].size() == 3);
  CHECK(e["parameters"]["resolution"] == 5);
  CHECK(e["parameters"]["threads"] == 1);
  REQUIRE(e["models"].size() == 1);
  const json& row = e["models"][0];
  CHECK(row["name"] == "tiny_torus");
  CHECK(row["converged"] == true);
  CHECK(row["gradient_norm"].get<double>() < 1e-8);
  CHECK(std::isfinite(row["energy"].get<double>()));
  CHECK(row["energy"].get<double>() > 0);  // the woven torus is bent: not the straight state
  CHECK(row["newton_iterations"].get<int>() > 1);
  CHECK(row["factorizations"].get<int>() >= row["newton_iterations"].get<int>());
  CHECK(row["history"].size() == size_t(row["newton_iterations"].get<int>()) + 1);
  CHECK(!row.contains("authors_seconds"));  // only the reference models at resolution 20 have one
  for (const char* k : {"sim_dofs", "seconds", "cpu_seconds", "assembly_seconds", "factor_seconds", "peak_rss_mb"})
    CHECK(row.contains(k));

  const fs::path de = dir / "design.json";
  r = weft_({"bench", "design", "--data", data.string(), "--models", "tiny_torus", "--stages", "paper",
             "--resolution", "5", "--threads", "1", "--out", de.string()});
  INFO("stdout: " << r.out << "\nstderr: " << r.err);
  REQUIRE(r.exitCode == 0);
  const json d = json::parse(weft::test::slurpFile(de));
  CHECK(d["schema"] == "weft.bench/1");
  CHECK(d["suite"] == "design");
  CHECK(d["parameters"]["stages"] == "paper");
  CHECK(d["machine"]["hardware_threads"].get<int>() >= 1);  // the suite's own field, kept
  CHECK(d["machine"]["cores"].get<int>() >= 1);
  REQUIRE(d["models"].size() == 1);
  const json& m = d["models"][0];
  CHECK(m["name"] == "tiny_torus");
  CHECK(m["resolution"] == 5);
  CHECK(m["paper_sim_fit"].get<double>() == Approx(0.0042));
  CHECK(m["paper_seconds"]["total"] == 3);
  // "paper" with two_stages_only: stages I and II ran, III and flipping did not
  CHECK(m["stage1"]["ran"] == true);
  CHECK(m["stage2"]["ran"] == true);
  CHECK(m["stage3"]["ran"] == false);
  CHECK(m["flip"]["ran"] == false);
  const double fit = m["sim_fit"].get<double>();
  CHECK(std::isfinite(fit));
  CHECK(fit > 0);
  CHECK(fit < 0.05);
  // the stage-II design fits at least as well as stage I's (the optimiser only accepts descent
  // of the objective; the max-distance metric is checked with slack)
  CHECK(fit <= 1.05 * m["stage1"]["sim_fit"].get<double>());
  fs::remove_all(dir);
}

TEST_CASE("weft bench: a bad models.json or an unknown model is one line and exit 2") {
  const fs::path dir = weft::test::tempDir("benchbad");
  struct Case {
    json extra;
    const char* expect;
  };
  const std::vector<Case> cases{{{{"ribbon_width", "wide"}}, "ribbon_width is not a number"},
                                {{{"ribbon_thickness", -1}}, "must be > 0"},
                                {{{"variable_width", true}, {"width_scale_range", {2, 1}}}, "width_scale_range"},
                                {{{"feature_weights", "0.01, x"}}, "feature_weights"}};
  int k = 0;
  for (const auto& c : cases) {
    const fs::path data = writeDataFolder(dir / ("d" + std::to_string(k++)), c.extra);
    for (const char* suite : {"equilibrium", "design"}) {
      const fs::path out = dir / "out.json";
      auto r = weft_({"bench", suite, "--data", data.string(), "--resolution", "5", "--out", out.string()});
      INFO(suite << " " << c.extra.dump() << "\nstderr: " << r.err);
      CHECK(r.exitCode == 2);
      CHECK(lines(r.err) == 1);
      CHECK(r.err.find("models.json") != std::string::npos);
      CHECK(r.err.find(c.expect) != std::string::npos);
      CHECK(!fs::exists(out));
    }
  }
  const fs::path data = writeDataFolder(dir / "ok");
  for (const char* suite : {"equilibrium", "design"}) {
    auto r = weft_({"bench", suite, "--data", data.string(), "--models", "tiny_torus,no_such_model", "--resolution", "5"});
    INFO(suite << " stderr: " << r.err);
    CHECK(r.exitCode == 2);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("no_such_model") != std::string::npos);
  }
  auto r = weft_({"bench", "tradeoff", "--data", data.string(), "--model", "no_such_model"});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("no_such_model") != std::string::npos);
  r = weft_({"bench", "equilibrium", "--data", (dir / "missing").string()});
  CHECK(r.exitCode == 2);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("models.json") != std::string::npos);
  fs::remove_all(dir);
}
