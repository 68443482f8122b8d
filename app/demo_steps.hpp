// Pieces of `weft demo` that depend on what this build contains (app/demo_steps.cpp).
#pragma once
#include <set>
#include <string>

namespace weft::app {
// The stages of `--stages TEXT` that this build can run (the demo runs what exists).
std::set<std::string> availableDesignStages(const std::string& text);
std::string describeStages(const std::set<std::string>& stages);
// Fabrication, rendering and the weaving guide of a design, into subfolders of `dir`.
void runDemoDownstream(const std::string& designPath, const std::string& dir);
}  // namespace weft::app
