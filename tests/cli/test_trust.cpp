// Issue 23: weft stays trustworthy whatever the user feeds it. Each test covers one of the
// defects found by the adversarial pass (numbered as in the issue) and runs the real binary.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli/run_process.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/design.hpp"

namespace fs = std::filesystem;
using weft::test::ProcOptions;
using weft::test::ProcResult;

namespace {

const fs::path kGood = fs::path(WEFT_SOURCE_DIR) / "tests" / "corpus" / "good";

ProcResult runWeft(const std::vector<std::string>& args, double timeout = 60) {
  std::vector<std::string> argv = {weft::test::weftBinary()};
  argv.insert(argv.end(), args.begin(), args.end());
  ProcOptions po;
  po.timeoutSeconds = timeout;
  return weft::test::runProcess(argv, po);
}

// A copy of the corpus' good target, graph and design in a fresh folder.
struct Inputs {
  fs::path dir, target, graph, design;
  explicit Inputs(const std::string& tag) : dir(weft::test::tempDir(tag)) {
    target = dir / "target.obj";
    graph = dir / "graph.obj";
    design = dir / "design.json";
    fs::copy_file(kGood / "target.obj", target);
    fs::copy_file(kGood / "graph.obj", graph);
    fs::copy_file(kGood / "design.json", design);
  }
  ~Inputs() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

std::string slurp(const fs::path& p) { return weft::test::slurpFile(p); }

void writeGraph(const fs::path& p, const weft::WeaveGraph& g, double scale = 1, Eigen::Vector3d shift = Eigen::Vector3d::Zero()) {
  std::ofstream os(p);
  os.precision(17);
  for (auto& v : g.nodes) os << "v " << scale * v.x() + shift.x() << " " << scale * v.y() + shift.y() << " " << scale * v.z() + shift.z() << "\n";
  for (auto& e : g.edges) os << "l " << e[0] + 1 << " " << e[1] + 1 << "\n";
}

}  // namespace

TEST_CASE("issue 23 (7): an output never replaces a given input file", "[cli][issue23]") {
  Inputs in("trust-overwrite");
  const std::string g0 = slurp(in.graph), t0 = slurp(in.target), d0 = slurp(in.design);
  ProcResult r = runWeft({"inspect", "--target", in.target.string(), "--graph", in.graph.string(), "--json", in.graph.string()});
  INFO(r.err);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find("would replace the input file") != std::string::npos);
  r = runWeft({"render", in.design.string(), "--out", in.design.string()});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("would replace the input file") != std::string::npos);
  r = runWeft({"graph", "--target", in.target.string(), "--spacing", "0.5", "--out", in.target.string()});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("would replace the input file") != std::string::npos);
  // the same file under another name (a relative path with ..)
  r = runWeft({"inspect", "--target", in.target.string(), "--graph", in.graph.string(), "--json",
            (in.dir / "." / ".." / in.dir.filename() / "target.obj").string()});
  CHECK(r.exitCode == 2);
  // a design whose --out folder holds its target as design.json
  fs::path out = in.dir / "out";
  fs::create_directories(out);
  fs::copy_file(in.target, out / "weave.obj");
  r = runWeft({"design", "--target", (out / "weave.obj").string(), "--graph", in.graph.string(), "--stages", "none",
            "--resolution", "5", "--out", out.string()});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("would replace the input file") != std::string::npos);
  CHECK(slurp(in.graph) == g0);
  CHECK(slurp(in.target) == t0);
  CHECK(slurp(in.design) == d0);
  CHECK(slurp(out / "weave.obj") == t0);
}

TEST_CASE("issue 23 (10): FIFOs refused up front, names with control characters printed escaped", "[cli][issue23]") {
  Inputs in("trust-fifo");
  const fs::path fifo = in.dir / "target.fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"inspect", "--target", fifo.string(), "--graph", in.graph.string()},
        std::vector<std::string>{"design", "--target", fifo.string(), "--graph", in.graph.string(), "--out", (in.dir / "o").string()},
        std::vector<std::string>{"render", fifo.string(), "--out", (in.dir / "r.png").string()}}) {
    ProcResult r = runWeft(args, 20);
    INFO(args[0] << ": " << r.err);
    CHECK(!r.timedOut);
    CHECK(r.exitCode == 2);
    CHECK(r.err.find("FIFO") != std::string::npos);
    CHECK(r.seconds < 5 * weft::test::timeScale());
  }
  const std::string nasty = (in.dir / "a\nb\x1b[31mred.obj").string();
  ProcResult r = runWeft({"inspect", "--target", nasty, "--graph", in.graph.string()});
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find("a\\nb\\x1b[31mred.obj: no such file") != std::string::npos);
  CHECK(r.err.find('\x1b') == std::string::npos);
}

TEST_CASE("issue 23 (8): an --out folder is locked for the run, stale locks are taken over", "[cli][issue23]") {
  Inputs in("trust-lock");
  fs::path out = in.dir / "out";
  fs::create_directories(out);
  const std::vector<std::string> args = {"design", "--target", in.target.string(), "--graph", in.graph.string(),
                                         "--stages", "none", "--resolution", "5", "--out", out.string()};
  {
    // this test process holds the lock, as a running weft would
    int fd = ::open((out / ".weft.lock").c_str(), O_RDWR | O_CREAT, 0644);
    REQUIRE(fd >= 0);
    REQUIRE(::flock(fd, LOCK_EX | LOCK_NB) == 0);
    const std::string pid = std::to_string(::getpid()) + "\n";
    REQUIRE(::write(fd, pid.data(), pid.size()) == (ssize_t)pid.size());
    ProcResult r = runWeft(args);
    INFO(r.err);
    CHECK(r.exitCode == 2);
    CHECK(weft::test::countLines(r.err) == 1);
    CHECK(r.err.find("in use by another weft run (PID " + std::to_string(::getpid()) + ")") != std::string::npos);
    CHECK(!fs::exists(out / "design.json"));
    ::close(fd);
  }
  // the holder died (its flock went with it), leaving the file: taken over
  weft::test::writeText((out / ".weft.lock").string(), "999999\n");
  ProcResult r = runWeft(args);
  INFO(r.err);
  CHECK(r.exitCode == 0);
  CHECK(fs::exists(out / "design.json"));
  CHECK(!fs::exists(out / ".weft.lock"));
}

TEST_CASE("issue 23 (8): a failed run leaves the previous checkpoint in place, and none when there was none", "[cli][issue23]") {
  Inputs in("trust-keep");
  fs::path out = in.dir / "out";
  fs::create_directories(out / "design.json");  // the final write fails (a folder has the name)
  const std::vector<std::string> args = {"design", "--target", in.target.string(), "--graph", in.graph.string(),
                                         "--stages", "1", "--resolution", "5", "--threads", "1", "--out", out.string()};
  ProcResult r = runWeft(args, 120);
  INFO(r.err);
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("design.json") != std::string::npos);
  CHECK(!fs::exists(out / "checkpoint.json"));
  const std::string previous = slurp(in.design);
  weft::test::writeText((out / "checkpoint.json").string(), previous);
  r = runWeft(args, 120);
  CHECK(r.exitCode == 2);
  CHECK(slurp(out / "checkpoint.json") == previous);
  for (const auto& f : weft::test::filesUnder(out)) CHECK(fs::path(f).filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("issue 23 (3): --resume verifies the checkpoint's inputs, options and stage", "[cli][issue23]") {
  Inputs in("trust-resume");
  fs::path out = in.dir / "out";
  fs::create_directories(out);
  nlohmann::json cp = nlohmann::json::parse(slurp(in.design));
  cp["stage"] = "stage1";
  cp["inputs"] = {{"target", in.target.string()}, {"target_hash", weft::hashFile(in.target.string())},
                  {"graph", in.graph.string()}, {"graph_hash", weft::hashFile(in.graph.string())}};
  cp["parameters"] = {{"width", 0.0}, {"thickness", 0.0}, {"accuracy", 0.0}, {"resolution", 5}};
  auto writeCheckpoint = [&](const nlohmann::json& j) { weft::test::writeText((out / "checkpoint.json").string(), j.dump(1)); };
  auto resume = [&](const fs::path& graph, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> a = {"design", "--target", in.target.string(), "--graph", graph.string(), "--resolution", "5",
                                  "--stages", "1", "--resume", "--out", out.string()};
    a.insert(a.end(), extra.begin(), extra.end());
    return runWeft(a, 120);
  };
  // another graph (same shape, different bytes)
  const fs::path other = in.dir / "other.obj";
  weft::test::writeText(other.string(), slurp(in.graph) + "# edited\n");
  writeCheckpoint(cp);
  const std::string before = slurp(out / "checkpoint.json");
  ProcResult r = resume(other);
  INFO(r.err);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find(in.graph.string()) != std::string::npos);
  CHECK(r.err.find(other.string()) != std::string::npos);
  CHECK(slurp(out / "checkpoint.json") == before);
  // another width
  r = resume(in.graph, {"--width", "0.3"});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("--width") != std::string::npos);
  // another resolution
  r = runWeft({"design", "--target", in.target.string(), "--graph", in.graph.string(), "--resolution", "7", "--stages", "1",
            "--resume", "--out", out.string()});
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("--resolution 5") != std::string::npos);
  // a stage weft never writes
  cp["stage"] = "stage7";
  writeCheckpoint(cp);
  r = resume(in.graph);
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("unknown stage 'stage7'") != std::string::npos);
}

TEST_CASE("issue 23 (9): render --color distance and guide --fab check the hashes they depend on", "[cli][issue23]") {
  Inputs in("trust-hash");
  fs::path out = in.dir / "d";
  ProcResult r = runWeft({"design", "--target", in.target.string(), "--graph", in.graph.string(), "--stages", "none",
                       "--resolution", "5", "--out", out.string()});
  REQUIRE(r.exitCode == 0);
  const std::string design = (out / "design.json").string();
  // the target edited after the design was made
  weft::test::writeText(in.target.string(), slurp(in.target) + "# moved a vertex, say\n");
  r = runWeft({"render", design, "--color", "distance", "--image", "64x64", "--out", (in.dir / "r.png").string()}, 120);
  INFO(r.err);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.err.find("hash") != std::string::npos);
  CHECK(r.err.find(in.target.string()) != std::string::npos);
  CHECK(!fs::exists(in.dir / "r.png"));
  // a fab folder made from another design
  fs::path fab = in.dir / "fab";
  fs::create_directories(fab);
  weft::test::writeText((fab / "fab_report.json").string(),
                        R"({"schema": "weft.fab/1", "status": "ok", "design_hash": "0123456789abcdef", "pieces": []})");
  r = runWeft({"guide", design, "--fab", fab.string(), "--image", "64x64", "--out", (in.dir / "g").string()}, 120);
  CHECK(r.exitCode == 2);
  CHECK(r.err.find("made from another design") != std::string::npos);
  CHECK(r.err.find(design) != std::string::npos);
  CHECK(!fs::exists(in.dir / "g" / "guide.pdf"));
  // weft fab records the design it was cut from
  r = runWeft({"fab", design, "--out", (in.dir / "fab2").string()}, 120);
  REQUIRE(r.exitCode == 0);
  nlohmann::json rep = nlohmann::json::parse(slurp(in.dir / "fab2" / "fab_report.json"));
  CHECK(rep["design_hash"] == weft::designContentHash(weft::loadDesign(design)));
}

TEST_CASE("issue 23 (2): stray vertices ignored with a warning, far or mis-scaled graphs refused", "[cli][issue23]") {
  Inputs in("trust-scale");
  // one unused vertex far away: the bounding box (and everything scaled by it) ignores it
  const fs::path stray = in.dir / "stray.obj";
  weft::test::writeText(stray.string(), slurp(in.target) + "v 50 50 50\n");
  ProcResult a = runWeft({"inspect", "--target", in.target.string(), "--graph", in.graph.string(), "--json", (in.dir / "a.json").string()});
  ProcResult b = runWeft({"inspect", "--target", stray.string(), "--graph", in.graph.string(), "--json", (in.dir / "b.json").string()});
  REQUIRE(a.exitCode == 0);
  REQUIRE(b.exitCode == 0);
  CHECK(nlohmann::json::parse(slurp(in.dir / "a.json"))["bbox_diagonal"] ==
        nlohmann::json::parse(slurp(in.dir / "b.json"))["bbox_diagonal"]);
  CHECK(b.err.find("warning: " + stray.string() + ": 1 vertices on no face ignored") != std::string::npos);
  // graphs 10x away, or scaled x0.5 / x1.5 about the target's centre
  weft::WeaveGraph g = weft::test::planarGridGraph(2);
  struct Case { const char* name; double scale; Eigen::Vector3d shift; const char* expect; };
  const Eigen::Vector3d c(1, 1, 0);
  std::vector<Case> cases = {{"far", 1, Eigen::Vector3d(20, 0, 0), "median edge lengths"},
                             {"x0.5", 0.5, 0.5 * c, "% of the target's"},
                             {"x1.5", 1.5, -0.5 * c, "% of the target's"}};
  for (const auto& k : cases) {
    INFO(k.name);
    const fs::path gp = in.dir / (std::string(k.name) + ".obj");
    writeGraph(gp, g, k.scale, k.shift);
    const std::vector<std::string> args = {"design", "--target", in.target.string(), "--graph", gp.string(), "--stages", "none",
                                           "--resolution", "5", "--out", (in.dir / k.name).string()};
    ProcResult r = runWeft(args);
    INFO(r.err);
    CHECK(r.exitCode == 2);
    CHECK(weft::test::countLines(r.err) == 1);
    CHECK(r.err.find(k.expect) != std::string::npos);
    CHECK(r.err.find("--allow-far-graph") != std::string::npos);
    std::vector<std::string> allowed = args;
    allowed.push_back("--allow-far-graph");
    CHECK(runWeft(allowed).exitCode == 0);
  }
}

// [slow]: four stage I + II runs of a small grid (~10 s each idle)
TEST_CASE("issue 23 (11): design.json is byte-identical across runs at 1 and 2 threads", "[cli][issue23][slow]") {
  Inputs in("trust-determinism");
  std::vector<std::string> texts;
  for (int threads : {1, 2, 1}) {
    fs::path out = in.dir / ("run" + std::to_string(texts.size()));
    ProcResult r = runWeft({"design", "--target", in.target.string(), "--graph", in.graph.string(), "--stages", "1,2",
                         "--resolution", "5", "--threads", std::to_string(threads), "--out", out.string()},
                        300);
    INFO(r.err);
    REQUIRE(r.exitCode == 0);
    texts.push_back(slurp(out / "design.json"));
    const nlohmann::json rep = nlohmann::json::parse(slurp(out / "report.json"));
    CHECK(rep.contains("total_seconds"));  // the timings live in report.json
    CHECK(rep["stage1"].contains("seconds"));
    CHECK(rep["threads"] == threads);
  }
  CHECK(texts[0].find("\"seconds\"") == std::string::npos);
  CHECK(texts[0] == texts[2]);
  CHECK(texts[0] == texts[1]);
}
