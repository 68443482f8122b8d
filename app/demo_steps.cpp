// The demo's downstream steps. Each module adds its step here as it lands.
#include "demo_steps.hpp"

#include <cstdio>
#include <sstream>

namespace weft::app {

std::set<std::string> availableDesignStages(const std::string& text) {
  (void)text;
  return {"none"};  // optimisation stages are added with the inverse-design module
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
