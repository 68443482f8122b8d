// Scripting the desktop UI: UI.json actions and widgets addressed by their visible label.
//
// UI.json is {"actions": [ ... ]}; each action is an object with "action" and its fields:
//   load {target, graph}        load_design {path}         output {path}
//   set {label, value}          click {label}              wait {until: "idle", timeout_s}
//   screenshot {path}           flip_crossing {id}         click_view {x, y}
//   dump_state {path}
// flip_crossing flips one crossing's over/under and re-solves (as clicking it in the view does);
// click_view moves the mouse to UI pixel (x, y), presses and releases the left button there (the
// real mouse path: hover, pick, flip) and fails when no crossing is under it; dump_state writes the
// UI state as JSON (GuiApp::stateJson) for tests.
// loadScript validates the whole file before anything runs (unknown action, missing field ->
// InputError "UI.json: action N: ...", exit 2). Labels are matched against a widget's visible
// label (the text before "##"), exactly. A widget submitted through ScriptedWidgets both draws
// itself (ImGui 1.86) and applies a pending scripted set/click addressed to its label, so scripts
// go through the same code path as the mouse. A label no widget has in a whole frame is an error.
#pragma once
#include <imgui.h>

#include <climits>

#include <nlohmann/json.hpp>

#include "gui/ui_script.hpp"
#include <string>
#include <vector>

namespace weft::gui {

// Widgets that a script can drive by visible label.
class ScriptedWidgets {
 public:
  enum class Request { None, Click, Set };
  enum class Outcome { Pending, Done, Disabled, Unseen, Invalid };

  // Queue a scripted input for the next frame(s).
  void requestClick(const std::string& label);
  void requestSet(const std::string& label, const nlohmann::json& value);
  void clearRequest();
  // After a frame: what happened to the pending request.
  Outcome outcome() const;
  const std::string& invalidReason() const { return m_invalid; }
  const std::string& requestLabel() const { return m_label; }
  void beginFrame();  // resets per-frame bookkeeping

  // ImGui widgets (same signatures as ImGui's where possible). `enabled` = false draws the widget
  // greyed out and makes scripted input wait.
  bool button(const char* label, bool enabled = true, const ImVec2& size = ImVec2(0, 0), bool primary = false);
  bool inputDouble(const char* label, double* v, double step, const char* format, bool enabled = true);
  // A scripted value outside [lo, hi] is refused (the script fails naming the label and range).
  bool inputInt(const char* label, int* v, bool enabled = true, int lo = INT_MIN, int hi = INT_MAX);
  bool inputText(const char* label, std::string* text, bool enabled = true, const char* hint = nullptr);
  bool checkbox(const char* label, bool* v, bool enabled = true);
  bool combo(const char* label, int* index, const std::vector<std::string>& items, bool enabled = true);
  bool sliderFloat(const char* label, float* v, float lo, float hi, const char* format, bool enabled = true);

  static std::string visibleLabel(const char* label);

 private:
  // True when the pending request targets this label; marks it seen.
  bool matches(const char* label, Request kind, bool enabled);
  void done() { m_done = true; }
  void invalid(const std::string& why) { m_invalid = why; }

  Request m_request = Request::None;
  std::string m_label;
  nlohmann::json m_value;
  bool m_seen = false, m_seenDisabled = false, m_done = false;
  std::string m_invalid;
};

}  // namespace weft::gui
