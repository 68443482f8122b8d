// The demo's downstream steps. Each module adds its step here as it lands.
#include "demo_steps.hpp"

#include <cstdio>
#include <sstream>

namespace weft::app {

std::set<std::string> availableDesignStages(const std::string& text) {
  // stages 3 and flip are not built yet: the demo runs what exists of what was asked
  std::set<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "all") { out.insert("1"); out.insert("2"); }
    else if (item == "1" || item == "2" || item == "none") out.insert(item);
  }
  if (out.empty()) out.insert("none");
  return out;
}

std::string describeStages(const std::set<std::string>& stages) {
  std::string s;
  for (auto& x : stages) s += (s.empty() ? "" : ",") + x;
  return s;
}

void runDemoDownstream(const std::string& designPath, const std::string& dir) {
  (void)designPath;
  (void)dir;
}

}  // namespace weft::app
