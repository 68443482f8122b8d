// UI.json scripts for the desktop UI: reading and validating the action list (the part of the
// scripting that needs no ImGui or GL context; gui_script.hpp drives the widgets). Format:
// {"actions": [{"action": NAME, ...fields}, ...]}; see gui_script.hpp for the actions.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace weft::gui {

struct ScriptAction {
  int index = 0;           // 1-based position in the file (for messages)
  std::string action;      // load, load_design, output, set, click, wait, screenshot, flip_crossing, click_view, dump_state
  nlohmann::json fields;   // the whole action object
  std::string str(const char* key) const;  // required string field (validated by loadScript)
};

// Reads and validates UI.json. Throws InputError naming the file, the action and the problem.
std::vector<ScriptAction> loadScript(const std::string& path);
// The same on bytes in memory (`name` is used in messages).
std::vector<ScriptAction> parseScript(const std::string& bytes, const std::string& name);

}  // namespace weft::gui
