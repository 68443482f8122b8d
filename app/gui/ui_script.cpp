// UI.json reading and validation (see ui_script.hpp). No ImGui or GL here, so the fuzz target
// (tests/fuzz/fuzz_ui_script.cpp) links it alone.
#include "gui/ui_script.hpp"

#include <map>

#include "weft/errors.hpp"
#include "weft/file_util.hpp"

namespace weft::gui {

std::string ScriptAction::str(const char* key) const { return fields.at(key).get<std::string>(); }

std::vector<ScriptAction> loadScript(const std::string& path) {
  return parseScript(readFileBytes(path, size_t(16) << 20), path);
}

std::vector<ScriptAction> parseScript(const std::string& bytes, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path, 0, "not valid JSON (truncated or corrupt?) at byte " + std::to_string(e.byte));
  } catch (const nlohmann::json::exception&) {
    throw InputError(path, 0, "not valid JSON: a number is too large");
  }
  if (!j.is_object() || !j.contains("actions") || !j["actions"].is_array())
    throw InputError(path, 0, "expected {\"actions\": [...]}");
  static const std::map<std::string, std::vector<const char*>> required = {
      {"load", {"target", "graph"}}, {"load_design", {"path"}}, {"output", {"path"}},
      {"set", {"label"}},            {"click", {"label"}},      {"wait", {}},
      {"screenshot", {"path"}},      {"flip_crossing", {}},      {"click_view", {}},
      {"dump_state", {"path"}}};
  std::vector<ScriptAction> out;
  int index = 0;
  for (const auto& a : j["actions"]) {
    ++index;
    std::string where = "action " + std::to_string(index);
    if (!a.is_object() || !a.contains("action") || !a["action"].is_string())
      throw InputError(path, 0, where + ": expected an object with an \"action\" name");
    std::string name = a["action"].get<std::string>();
    auto it = required.find(name);
    if (it == required.end())
      throw InputError(path, 0,
                       where + ": unknown action '" + name +
                           "' (use load, load_design, output, set, click, wait, screenshot, flip_crossing, click_view, dump_state)");
    for (const char* key : it->second)
      if (!a.contains(key) || !a[key].is_string())
        throw InputError(path, 0, where + " (" + name + "): missing string field \"" + key + "\"");
    if (name == "set" && !a.contains("value"))
      throw InputError(path, 0, where + " (set): missing field \"value\"");
    if (name == "flip_crossing" &&
        !(a.contains("id") && a["id"].is_number_integer() && a["id"].get<long long>() >= 0))
      throw InputError(path, 0, where + " (flip_crossing): \"id\" must be a crossing id (a whole number >= 0)");
    if (name == "click_view")
      for (const char* key : {"x", "y"})
        if (!(a.contains(key) && a[key].is_number() && a[key].get<double>() >= 0))
          throw InputError(path, 0, where + " (click_view): \"" + key + "\" must be a pixel position (a number >= 0)");
    if (name == "wait") {
      if (a.contains("until") && a["until"] != "idle")
        throw InputError(path, 0, where + " (wait): \"until\" must be \"idle\"");
      if (a.contains("timeout_s") && !(a["timeout_s"].is_number() && a["timeout_s"].get<double>() > 0))
        throw InputError(path, 0, where + " (wait): \"timeout_s\" must be a positive number");
    }
    ScriptAction s;
    s.index = index;
    s.action = name;
    s.fields = a;
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace weft::gui
