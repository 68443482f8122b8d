// The weft executable on bad input: exit code 2, exactly one line on stderr naming the file,
// and no output files written. Runs the real binary.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fixtures.hpp"
#include "test_support.hpp"
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {
struct Result {
  int code = -1;
  std::string err, out;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Result runWeft(const std::string& args, const fs::path& dir) {
  fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  std::string cmd = "timeout 60 " + weft::test::weftBinary() + " " + args + " >" + out.string() + " 2>" + err.string();
  int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

int countLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}
}  // namespace

TEST_CASE("weft: bad inputs exit 2 with one line naming the file and leave no output") {
  auto dir = weft::test::tempDir("cli");
  auto good = weft::test::writeText((dir / "good.obj").string(), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  auto gridPath = (dir / "grid.obj").string();
  {
    weft::WeaveGraph g = weft::test::planarGridGraph(2);
    std::ofstream os(gridPath);
    for (auto& p : g.nodes) os << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (auto& e : g.edges) os << "l " << e[0] + 1 << " " << e[1] + 1 << "\n";
  }
  struct Case { std::string name, file, args, expect; };
  std::vector<Case> cases = {
      {"nan target", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "inspect --target @ --graph " + gridPath, ":1:"},
      {"empty graph", "", "inspect --target " + good + " --graph @", "empty file"},
      {"valence 5 graph", "v 0 0 0\nv 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nl 1 2\nl 1 3\nl 1 4\nl 1 5\nl 1 6\n",
       "design --stages none --target " + good + " --graph @ --out " + (dir / "outA").string(), "valence 5"},
      {"binary target", std::string("\x7f" "ELF\x02\x01\x01\x00\x00\x00", 10),
       "design --stages none --target @ --graph " + gridPath + " --out " + (dir / "outB").string(), "binary"},
      {"bad resolution", "v 0 0 0\n", "inspect --target " + good + " --graph " + gridPath + " --resolution 3", "resolution"},
      {"bad width", "v 0 0 0\n", "design --stages none --target " + good + " --graph " + gridPath + " --width 12parsecs --out " + (dir / "outC").string(), "--width"},
      {"bad variable width", "v 0 0 0\n", "design --stages none --target " + good + " --graph " + gridPath + " --variable-width 1.5,0.5 --out " + (dir / "outD").string(), "--variable-width"},
      {"variable width no comma", "v 0 0 0\n", "design --stages none --target " + good + " --graph " + gridPath + " --variable-width 0.5 --out " + (dir / "outE").string(), "--variable-width"},
  };
  for (auto& c : cases) {
    INFO(c.name);
    std::string file = (dir / ("case_" + std::to_string(&c - &cases[0]) + ".obj")).string();
    weft::test::writeText(file, c.file);
    std::string args = c.args;
    auto at = args.find('@');
    if (at != std::string::npos) args.replace(at, 1, file);
    Result r = runWeft(args, dir);
    CHECK(r.code == 2);
    CHECK(countLines(r.err) == 1);
    CHECK(r.err.find(c.expect) != std::string::npos);
    if (at != std::string::npos) CHECK(r.err.find(file) != std::string::npos);
  }
  for (const char* d : {"outA", "outB", "outC", "outD", "outE"}) CHECK(!fs::exists(dir / d / "design.json"));
  Result r = runWeft("frobnicate --now", dir);
  CHECK(r.code == 2);
  CHECK(countLines(r.err) == 1);
  r = runWeft("inspect --target " + (dir / "nope.obj").string() + " --graph " + gridPath, dir);
  CHECK(r.code == 2);
  CHECK(r.err.find("nope.obj: no such file") != std::string::npos);
  r = runWeft("inspect --target " + dir.string() + " --graph " + gridPath, dir);
  CHECK(r.code == 2);
  CHECK(r.err.find("is a directory") != std::string::npos);
}

TEST_CASE("weft inspect and design --stages none on a generated grid") {
  auto dir = weft::test::tempDir("cli2");
  auto target = weft::test::writeText((dir / "t.obj").string(), "v -0.2 -0.2 0\nv 3.2 -0.2 0\nv 3.2 3.2 0\nv -0.2 3.2 0\nf 1 2 3 4\n");
  auto gridPath = (dir / "grid.obj").string();
  {
    weft::WeaveGraph g = weft::test::planarGridGraph(3);
    std::ofstream os(gridPath);
    for (auto& p : g.nodes) os << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (auto& e : g.edges) os << "l " << e[0] + 1 << ".0 " << e[1] + 1 << ".0\n";
  }
  Result r = runWeft("inspect --target " + target + " --graph " + gridPath + " --resolution 8 --json " +
                         (dir / "i.json").string(), dir);
  REQUIRE(r.code == 0);
  auto j = nlohmann::json::parse(slurp(dir / "i.json"));
  CHECK(j["crossings"] == 16);
  CHECK(j["ribbons"] == 8);
  CHECK(j["sim_dofs"] == 24 * (4 * 8 - 11) + 9 * 16);
  r = runWeft("design --stages none --target " + target + " --graph " + gridPath + " --resolution 6 --out " +
                  (dir / "d").string(), dir);
  REQUIRE(r.code == 0);
  for (const char* f : {"design.json", "report.json", "convergence.csv", "weave.obj"}) CHECK(fs::exists(dir / "d" / f));
  auto rep = nlohmann::json::parse(slurp(dir / "d" / "report.json"));
  for (const char* k : {"schema", "crossings", "ribbons", "segments", "sim_dofs", "design_dofs", "resolution", "threads",
                        "sim_fit", "mean_fit", "max_separation_force", "separating_crossings", "stage1", "stage2",
                        "stage3", "flip", "total_seconds", "cpu_seconds"})
    CHECK(rep.contains(k));
  for (const char* s : {"stage1", "stage2", "stage3", "flip"})
    for (const char* k : {"ran", "seconds", "cpu_seconds", "iterations", "objective", "sim_fit", "converged"})
      CHECK(rep[s].contains(k));
}
