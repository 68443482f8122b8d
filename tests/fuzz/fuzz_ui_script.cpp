// libFuzzer target: the UI.json script parser of `weft gui --script` (weft::gui::parseScript,
// app/gui/ui_script.cpp, no GL or ImGui). Any input must give a validated action list (every
// required string field present) or throw weft::InputError.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "gui/ui_script.hpp"
#include "weft/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    auto actions = weft::gui::parseScript(bytes, "fuzz.json");
    for (const auto& a : actions) {
      if (a.action == "click" || a.action == "set") (void)a.str("label");
      if (a.action == "load") { (void)a.str("target"); (void)a.str("graph"); }
      if (a.action == "output" || a.action == "screenshot" || a.action == "load_design") (void)a.str("path");
    }
  } catch (const weft::InputError&) {
  }
  return 0;
}
