// The stored bad-input corpus (tests/corpus/, manifest cases.txt, nonsense command lines in
// flags.txt) run through the real weft executable. Every case must end with exit code 2 within
// a few seconds, exactly one line on stderr that names the file (and line where the manifest
// says so), and no file in the case's --out folder. The 10 MB-line input is generated here.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/run_process.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path kCorpus = fs::path(WEFT_SOURCE_DIR) / "tests" / "corpus";
// "within seconds": 5 s per case in a normal build (each takes ~0.2 s when idle), times
// weft::test::timeScale() in a sanitizer build.
constexpr double kMaxSeconds = 5.0;

std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
}

std::vector<std::string> splitArgs(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string a;
  while (is >> a) out.push_back(a);
  return out;
}

struct Env {
  fs::path tmp = weft::test::tempDir("corpus");
  std::string big, flat, dir;
  int outCounter = 0;
  Env() {
    big = (tmp / "ten_mb_line.obj").string();
    std::ofstream os(big, std::ios::binary);
    os << "v 0 0 0 ";
    std::string chunk(1 << 20, '1');
    for (int k = 0; k < 10; ++k) os << chunk;
    os << "\nv 1 0 0\n";
    // a long chain of nodes in the plane x = 0 (duplicate-node merging must stay linear), ending
    // in a self-loop on line 140001
    flat = (tmp / "flat_chain.obj").string();
    std::ofstream fl(flat);
    for (int i = 0; i < 120000; ++i) fl << "v 0 " << (i % 400) << " " << (i / 400) << "\n";
    for (int i = 1; i <= 20000; ++i) fl << "l " << i << " " << i + 1 << "\n";
    fl << "l 5 5\n";
    dir = (tmp / "a_directory").string();
    fs::create_directories(dir);
  }
  ~Env() {
    std::error_code ec;
    fs::remove_all(tmp, ec);
  }
  std::string expand(std::string s, const std::string& file, const std::string& out) const {
    replaceAll(s, "{T}", (kCorpus / "good" / "target.obj").string());
    replaceAll(s, "{G}", (kCorpus / "good" / "graph.obj").string());
    replaceAll(s, "{D}", (kCorpus / "good" / "design.json").string());
    replaceAll(s, "{C}", kCorpus.string());
    replaceAll(s, "{BIG}", big);
    replaceAll(s, "{FLAT}", flat);
    replaceAll(s, "{DIR}", dir);
    replaceAll(s, "{OUT}", out);
    if (!file.empty()) replaceAll(s, "@", file);
    return s;
  }
};

// Runs one case and checks the contract. `mustName` is the file the message has to name.
void runCase(const std::string& label, const std::vector<std::string>& args, const std::string& mustName,
             const std::string& expected, const fs::path& out) {
  INFO("case: " << label);
  std::vector<std::string> argv = {weft::test::weftBinary()};
  argv.insert(argv.end(), args.begin(), args.end());
  weft::test::ProcOptions po;
  po.timeoutSeconds = 30;
  po.cwd = kCorpus.string();  // UI scripts name corpus files relative to it
  weft::test::ProcResult r = weft::test::runProcess(argv, po);
  INFO("stderr: " << r.err.substr(0, 600));
  CHECK(!r.timedOut);
  CHECK(r.signal == 0);
  CHECK(r.exitCode == 2);
  CHECK(weft::test::countLines(r.err) == 1);
  CHECK(r.seconds < kMaxSeconds * weft::test::timeScale());
  if (!mustName.empty()) CHECK(r.err.find(mustName) != std::string::npos);
  // EXPECTED: parts separated by " ... ", found in this order
  size_t from = 0;
  for (size_t start = 0; start <= expected.size();) {
    size_t sep = expected.find(" ... ", start);
    std::string part = expected.substr(start, sep == std::string::npos ? std::string::npos : sep - start);
    if (!part.empty()) {
      INFO("expected part: " << part);
      size_t at = r.err.find(part, from);
      CHECK(at != std::string::npos);
      if (at != std::string::npos) from = at + part.size();
    }
    if (sep == std::string::npos) break;
    start = sep + 5;
  }
  auto left = weft::test::filesUnder(out);
  INFO("left in --out: " << (left.empty() ? "" : left.front()));
  CHECK(left.empty());
}

// Whether this weft has the `gui` subcommand (not in WEFT_BUILD_GUI=OFF builds such as the
// sanitizer build): the UI-script cases are skipped without it.
bool guiAvailable() {
  weft::test::ProcOptions po;
  po.timeoutSeconds = 30;
  // (`weft gui --help` is no test: without the subcommand CLI11 prints the top-level help, exit 0)
  weft::test::ProcResult r = weft::test::runProcess({weft::test::weftBinary(), "--help"}, po);
  return r.exitCode == 0 && r.out.find("\n  gui ") != std::string::npos;
}

}  // namespace

TEST_CASE("bad-input corpus: every case exits 2 with one line naming the file, quickly, writing nothing") {
  REQUIRE(fs::exists(kCorpus / "cases.txt"));
  Env env;
  std::ifstream in(kCorpus / "cases.txt");
  std::string line;
  int n = 0, skipped = 0;
  const bool gui = guiAvailable();
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    size_t p1 = line.find('|'), p2 = line.find('|', p1 + 1);
    REQUIRE(p2 != std::string::npos);
    std::string file = trim(line.substr(0, p1));
    std::string args = trim(line.substr(p1 + 1, p2 - p1 - 1)), expected = trim(line.substr(p2 + 1));
    if (!gui && args.rfind("gui", 0) == 0) {
      ++skipped;
      continue;
    }
    std::string abs = file == "-" ? "" : (kCorpus / file).string();
    if (!abs.empty()) REQUIRE(fs::exists(abs));
    fs::path out = env.tmp / ("out" + std::to_string(env.outCounter++));
    fs::create_directories(out);
    std::string argText = env.expand(args, abs, out.string());
    runCase(line, splitArgs(argText), abs, env.expand(expected, abs, out.string()), out);
    ++n;
  }
  if (skipped) WARN("skipped " << skipped << " UI-script cases: this weft was built without the GUI");
  CHECK(n + skipped > 150);
}

TEST_CASE("bad-input corpus: nonsense command lines (flags.txt) exit 2 with one line and write nothing") {
  Env env;
  std::ifstream in(kCorpus / "flags.txt");
  REQUIRE(in);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    fs::path out = env.tmp / ("out" + std::to_string(env.outCounter++));
    fs::create_directories(out);
    runCase(line, splitArgs(env.expand(line, "", out.string())), "", "", out);
    ++n;
  }
  CHECK(n > 40);
}

TEST_CASE("good-input variants (BOM, CR-only, stray vertex, scaled pairs) read like the plain pair", "[corpus][issue23]") {
  Env env;
  auto inspect = [&](const std::string& t, const std::string& g) {
    const fs::path json = env.tmp / ("inspect" + std::to_string(env.outCounter++) + ".json");
    weft::test::ProcOptions po;
    po.timeoutSeconds = 30;
    weft::test::ProcResult r = weft::test::runProcess(
        {weft::test::weftBinary(), "inspect", "--target", (kCorpus / "good" / t).string(), "--graph",
         (kCorpus / "good" / g).string(), "--resolution", "5", "--json", json.string()},
        po);
    INFO(t << " + " << g << ": " << r.err);
    REQUIRE(r.exitCode == 0);
    return nlohmann::json::parse(weft::test::slurpFile(json));
  };
  const nlohmann::json base = inspect("target.obj", "graph.obj");
  struct Pair { const char *t, *g; double scale; };
  for (const Pair& p : {Pair{"target_bom.obj", "graph_bom_crlf.obj", 1}, Pair{"target_cr_only.obj", "graph_cr_only.obj", 1},
                        Pair{"target_stray_vertex.obj", "graph.obj", 1}, Pair{"target_scaled_1e-6.obj", "graph_scaled_1e-6.obj", 1e-6},
                        Pair{"target_scaled_1e4.obj", "graph_scaled_1e4.obj", 1e4}}) {
    INFO(p.t << " + " << p.g);
    const nlohmann::json j = inspect(p.t, p.g);
    for (const char* k : {"crossings", "ribbons", "segments", "sim_dofs", "design_dofs", "target_triangles", "graph_nodes"})
      CHECK(j[k] == base[k]);
    CHECK(j["bbox_diagonal"].get<double>() == Approx(p.scale * base["bbox_diagonal"].get<double>()).epsilon(1e-12));
  }
}
