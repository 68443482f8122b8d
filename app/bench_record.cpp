// The head of every `weft bench` JSON record: what ran, where and when, so that a kept record
// (docs/benchmarks/, summarised by docs/benchmarks/make_summary.py into docs/benchmarks.md) can be
// judged later. The commit is `git describe` of the source tree when the binary was built
// (generated weft_build_info.hpp, see app/CMakeLists.txt), "unknown" outside a git checkout.
#include <sys/utsname.h>

#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>
#include <thread>

#include "bench_suites.hpp"
#include "weft_build_info.hpp"

namespace weft::app {

namespace {
// "model name" of the first processor in /proc/cpuinfo ("" when absent).
std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, 10, "model name") != 0) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) break;
    const auto b = line.find_first_not_of(" \t", colon + 1);
    return b == std::string::npos ? std::string() : line.substr(b);
  }
  return {};
}

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}
}  // namespace

nlohmann::json benchMachine() {
  nlohmann::json m;
  m["cores"] = std::thread::hardware_concurrency();
  m["cpu_model"] = cpuModel();
  double l[3] = {-1, -1, -1};
  const int n = getloadavg(l, 3);
  auto r2 = [](double v) { return std::round(v * 100) / 100; };
  m["load_average"] = n == 3 ? nlohmann::json::array({r2(l[0]), r2(l[1]), r2(l[2])}) : nlohmann::json::array();
  utsname u{};
  if (uname(&u) == 0) m["system"] = std::string(u.sysname) + " " + u.release;
  return m;
}

nlohmann::json benchRecordHead(const std::string& suite, const nlohmann::json& parameters) {
  nlohmann::json r;
  r["schema"] = "weft.bench/1";
  r["suite"] = suite;
  r["commit"] = WEFT_GIT_DESCRIBE;
  r["date"] = utcNow();
  r["machine"] = benchMachine();
  r["parameters"] = parameters;
  return r;
}

}  // namespace weft::app
