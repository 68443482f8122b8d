// Fault behaviour of the real weft executable (issue 8): SIGINT / SIGTERM during `weft design`
// stop with exit 130 and a checkpoint that `--resume` continues from (the finished stages are not
// rerun and the resumed run ends with the same stages done as an uninterrupted one); SIGKILL
// leaves the last stage checkpoint intact and `--resume` finishes from it; a full disk
// (RLIMIT_FSIZE with SIGXFSZ ignored, which also binds root) and an unwritable output folder
// end with one clear line, a non-zero exit and the previous outputs byte-for-byte intact, with no
// temporary files left; design's four output files are replaced as one set or not at all. Also:
// the same input and thread count give bit-identical designs.
// Wall-clock limits scale with weft::test::timeScale() (sanitizer builds run weft ~10x slower);
// the interrupt/resume runs give stage II a time budget, so each run is a few seconds in any build.
#include <sys/resource.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "cli/run_process.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using weft::test::ChildProcess;
using weft::test::ProcOptions;
using weft::test::ProcResult;

namespace {

struct Inputs {
  fs::path dir, target, graph;
};

// A (m+1) x (m+1) planar grid over a square target a little larger: a full design takes a few seconds.
Inputs makeInputs(const std::string& tag, int m = 4) {
  Inputs in;
  in.dir = weft::test::tempDir(tag);
  in.target = in.dir / "target.obj";
  in.graph = in.dir / "graph.obj";
  // a margin of 0.2 around the grid: the graph's extent within 20 % of the target's (weft design checks)
  const double e = m + 0.2;
  weft::test::writeText(in.target.string(), "v -0.2 -0.2 0\nv " + std::to_string(e) + " -0.2 0\nv " + std::to_string(e) + " " +
                                                std::to_string(e) + " 0\nv -0.2 " + std::to_string(e) + " 0\nf 1 2 3\nf 1 3 4\n");
  weft::WeaveGraph g = weft::test::planarGridGraph(m);
  std::ofstream os(in.graph);
  os.precision(17);
  for (auto& p : g.nodes) os << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
  for (auto& ed : g.edges) os << "l " << ed[0] + 1 << " " << ed[1] + 1 << "\n";
  return in;
}

std::vector<std::string> designArgs(const Inputs& in, const fs::path& out, const std::vector<std::string>& extra = {},
                                    int threads = 1, int resolution = 5) {
  std::vector<std::string> a = {weft::test::weftBinary(), "design", "--target", in.target.string(), "--graph",
                                in.graph.string(), "--out", out.string(), "--resolution", std::to_string(resolution),
                                "--threads", std::to_string(threads)};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

nlohmann::json readJson(const fs::path& p) { return nlohmann::json::parse(weft::test::slurpFile(p)); }

bool hasTemporaries(const fs::path& dir) {
  for (const auto& f : weft::test::filesUnder(dir))
    if (fs::path(f).filename().string().find(".tmp") != std::string::npos) return true;
  return false;
}

// The interrupt/resume tests are about stopping and continuing, not about stage II converging:
// a 2 s stage-II budget bounds every run (the SIGINT lands in stage II either way).
const std::vector<std::string> kResumeStages = {"--stages", "1,2,flip", "--time-budget", "2"};

std::vector<std::string> withFlags(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Rows of convergence.csv whose first column (the stage: 1, 2, 3, flip or refine) is `stage`.
int stageRows(const fs::path& csv, const std::string& stage) {
  std::ifstream in(csv);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) n += line.rfind(stage + ",", 0) == 0;
  return n;
}

// Starts a design, waits for the stage-I checkpoint, then sends `sig`. Returns the outcome.
ProcResult interruptAfterCheckpoint(const Inputs& in, const fs::path& out, int sig) {
  ProcOptions po;
  po.timeoutSeconds = 240;
  ChildProcess child(designArgs(in, out, kResumeStages), po);
  const fs::path cp = out / "checkpoint.json";
  while (child.running() && !fs::exists(cp) && child.elapsed() < 200 * weft::test::timeScale())
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  child.sendSignal(sig);
  return child.wait();
}

void checkResumed(const Inputs& in, const fs::path& out, const nlohmann::json& reference) {
  const std::string saved = readJson(out / "checkpoint.json").value("stage", "");
  ProcOptions po;
  po.timeoutSeconds = 240;
  ProcResult r = weft::test::runProcess(designArgs(in, out, withFlags(kResumeStages, {"--resume"})), po);
  INFO("resume stderr: " << r.err);
  REQUIRE(r.exitCode == 0);
  auto rep = readJson(out / "report.json");
  for (const char* s : {"stage1", "stage2", "stage3", "flip", "refine"}) CHECK(rep[s]["ran"] == reference[s]["ran"]);
  CHECK(rep["last_stage"] == reference["last_stage"]);
  if (saved == "stage1") CHECK(stageRows(out / "convergence.csv", "2") > 0);  // stage II ran here
  CHECK(stageRows(out / "convergence.csv", "1") == 0);  // stage I came from the checkpoint
  CHECK(std::isfinite(rep["sim_fit"].get<double>()));
  CHECK(fs::exists(out / "design.json"));
  CHECK(!hasTemporaries(out));
}

}  // namespace

TEST_CASE("weft design: SIGINT and SIGTERM save a checkpoint, exit 130, and --resume finishes", "[faults]") {
  Inputs in = makeInputs("faults-int");
  ProcOptions po;
  po.timeoutSeconds = 240;
  ProcResult ref = weft::test::runProcess(designArgs(in, in.dir / "ref", kResumeStages), po);
  REQUIRE(ref.exitCode == 0);
  REQUIRE(stageRows(in.dir / "ref" / "convergence.csv", "1") > 0);  // the row count below can fail
  const auto reference = readJson(in.dir / "ref" / "report.json");
  REQUIRE(reference["stage1"]["ran"] == true);
  REQUIRE(reference["stage2"]["ran"] == true);
  for (int sig : {SIGINT, SIGTERM}) {
    INFO("signal " << sig);
    fs::path out = in.dir / ("sig" + std::to_string(sig));
    ProcResult r = interruptAfterCheckpoint(in, out, sig);
    INFO("stderr: " << r.err);
    REQUIRE(r.exitCode == 130);
    CHECK(weft::test::countLines(r.err) == 1);
    CHECK(r.err.find("checkpoint.json") != std::string::npos);
    REQUIRE(fs::exists(out / "checkpoint.json"));
    auto cp = readJson(out / "checkpoint.json");
    CHECK((cp["stage"] == "stage1" || cp["stage"] == "stage2"));
    CHECK(!fs::exists(out / "design.json"));  // an interrupted run writes no final outputs
    CHECK(!hasTemporaries(out));
    checkResumed(in, out, reference);
  }
}

TEST_CASE("weft design: after SIGKILL, --resume restarts from the last stage checkpoint", "[faults]") {
  Inputs in = makeInputs("faults-kill");
  fs::path out = in.dir / "out";
  ProcResult r = interruptAfterCheckpoint(in, out, SIGKILL);
  REQUIRE(r.signal == SIGKILL);
  REQUIRE(fs::exists(out / "checkpoint.json"));
  auto cp = readJson(out / "checkpoint.json");  // complete JSON: written atomically
  CHECK(cp["schema"] == "weft.design/1");
  CHECK(!fs::exists(out / "design.json"));
  nlohmann::json reference = {{"stage1", {{"ran", true}}}, {"stage2", {{"ran", true}}}, {"stage3", {{"ran", false}}},
                              {"flip", {{"ran", true}}}, {"refine", {{"ran", true}}}, {"last_stage", "refine"}};
  checkResumed(in, out, reference);
}

TEST_CASE("full disk: a write that cannot complete is one clear error and leaves the old outputs intact", "[faults]") {
  Inputs in = makeInputs("faults-disk", 2);
  fs::path out = in.dir / "out";
  ProcResult first = weft::test::runProcess(designArgs(in, out, {"--stages", "none"}));
  REQUIRE(first.exitCode == 0);
  std::map<std::string, std::string> before;
  for (const auto& f : weft::test::filesUnder(out)) before[f] = weft::test::slurpFile(f);
  REQUIRE(before.size() >= 4);
  ProcOptions full;
  full.inChild = [] {  // every file this process writes is capped at 4 KB: a "full disk"
    ::signal(SIGXFSZ, SIG_IGN);
    rlimit rl{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &rl);
  };
  // a different resolution: the new design.json would differ from the old one
  ProcResult r = weft::test::runProcess(designArgs(in, out, {"--stages", "none"}, 1, 6), full);
  INFO("stderr: " << r.err);
  CHECK(r.exitCode != 0);
  CHECK(r.signal == 0);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find("cannot write") != std::string::npos);
  CHECK(r.err.find(out.string()) != std::string::npos);
  for (const auto& [f, bytes] : before) CHECK(weft::test::slurpFile(f) == bytes);
  CHECK(weft::test::filesUnder(out).size() == before.size());
  CHECK(!hasTemporaries(out));

  // fab and render outputs too
  fs::path fab = in.dir / "fab";
  ProcResult f1 = weft::test::runProcess({weft::test::weftBinary(), "fab", (out / "design.json").string(), "--out", fab.string()});
  REQUIRE(f1.exitCode == 0);
  std::map<std::string, std::string> fabBefore;
  for (const auto& f : weft::test::filesUnder(fab)) fabBefore[f] = weft::test::slurpFile(f);
  ProcResult f2 = weft::test::runProcess(
      {weft::test::weftBinary(), "fab", (out / "design.json").string(), "--out", fab.string(), "--spacing", "5mm"}, full);
  INFO("fab stderr: " << f2.err);
  CHECK(f2.exitCode != 0);
  CHECK(weft::test::countLines(f2.err) == 1);
  for (const auto& [f, bytes] : fabBefore) CHECK(weft::test::slurpFile(f) == bytes);
  CHECK(!hasTemporaries(fab));
  fs::path png = in.dir / "r.png";
  ProcResult g2 = weft::test::runProcess(
      {weft::test::weftBinary(), "render", (out / "design.json").string(), "--out", png.string()}, full);
  INFO("render stderr: " << g2.err);
  CHECK(g2.exitCode != 0);
  CHECK(weft::test::countLines(g2.err) == 1);
  CHECK(!fs::exists(png));
  CHECK(!hasTemporaries(in.dir));
}

TEST_CASE("weft design: the output files are replaced as one set or not at all", "[faults]") {
  Inputs in = makeInputs("faults-set", 2);
  fs::path out = in.dir / "out";
  ProcResult first = weft::test::runProcess(designArgs(in, out, {"--stages", "none"}));
  REQUIRE(first.exitCode == 0);
  std::map<std::string, std::string> before;
  for (const char* f : {"design.json", "report.json", "convergence.csv"})
    before[f] = weft::test::slurpFile(out / f);
  // weave.obj, the last file written, cannot be replaced: its name is taken by a folder
  fs::remove(out / "weave.obj");
  fs::create_directories(out / "weave.obj");
  ProcResult r = weft::test::runProcess(designArgs(in, out, {"--stages", "none"}, 1, 6));
  INFO("stderr: " << r.err);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find("weave.obj") != std::string::npos);
  for (const auto& [f, bytes] : before) CHECK(weft::test::slurpFile(out / f) == bytes);  // none replaced
  CHECK(!hasTemporaries(out));
  // the same run without the obstacle does replace them (so the check above can fail)
  fs::remove(out / "weave.obj");
  ProcResult ok = weft::test::runProcess(designArgs(in, out, {"--stages", "none"}, 1, 6));
  REQUIRE(ok.exitCode == 0);
  CHECK(weft::test::slurpFile(out / "design.json") != before["design.json"]);
  CHECK(fs::is_regular_file(out / "weave.obj"));
  CHECK(!hasTemporaries(out));
}

TEST_CASE("unwritable output folder: one clear line, non-zero exit, nothing written", "[faults]") {
  Inputs in = makeInputs("faults-unwritable", 2);
  // A folder under a regular file cannot be created, even by root (ENOTDIR).
  fs::path blocker = in.dir / "plain-file";
  weft::test::writeText(blocker.string(), "not a folder\n");
  ProcResult r = weft::test::runProcess(designArgs(in, blocker / "out", {"--stages", "none"}));
  INFO("stderr: " << r.err);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find((blocker / "out").string()) != std::string::npos);
  CHECK(weft::test::slurpFile(blocker) == "not a folder\n");
  // --out naming an existing file
  r = weft::test::runProcess(designArgs(in, blocker, {"--stages", "none"}));
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(weft::test::slurpFile(blocker) == "not a folder\n");
  // an output whose name is taken by a folder: the rename cannot replace it (root included)
  fs::path out = in.dir / "out";
  fs::create_directories(out / "design.json");
  r = weft::test::runProcess(designArgs(in, out, {"--stages", "none"}));
  INFO("stderr: " << r.err);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find("design.json") != std::string::npos);
  CHECK(fs::is_directory(out / "design.json"));
  CHECK(!hasTemporaries(out));
  // permission bits (only meaningful when not root: root ignores them)
  if (::geteuid() != 0) {
    fs::path ro = in.dir / "readonly";
    fs::create_directories(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    r = weft::test::runProcess(designArgs(in, ro, {"--stages", "none"}));
    CHECK(r.exitCode == 2);
    CHECK(weft::test::countLines(r.err) == 1);
    CHECK(weft::test::filesUnder(ro).empty());
    fs::permissions(ro, fs::perms::owner_all);
  }
}

// [slow]: two full stage I + II runs, minutes under ASan; the Release run (./weft.sh test) has it.
TEST_CASE("determinism: the same input and thread count give bit-identical designs", "[faults][determinism][slow]") {
  Inputs in = makeInputs("determinism", 3);
  std::vector<nlohmann::json> designs;
  for (int k = 0; k < 2; ++k) {
    fs::path out = in.dir / ("run" + std::to_string(k));
    // --threads 2: TBB reductions and the assembly must not depend on scheduling
    std::vector<std::string> args = designArgs(in, out, {"--stages", "1,2"}, 2);
    ProcOptions po;
    po.timeoutSeconds = 240;
    ProcResult r = weft::test::runProcess(args, po);
    INFO("stderr: " << r.err);
    REQUIRE(r.exitCode == 0);
    designs.push_back(readJson(out / "design.json"));
  }
  const auto& a = designs[0];
  const auto& b = designs[1];
  REQUIRE(a["p"].size() > 0);
  CHECK(a["p"] == b["p"]);
  CHECK(a["x"] == b["x"]);
  CHECK(a["ribbons"] == b["ribbons"]);
  CHECK(a["crossings"] == b["crossings"]);
  CHECK(a["metrics"] == b["metrics"]);
  CHECK(a["source_frames"] == b["source_frames"]);
}
