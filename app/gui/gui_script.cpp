// UI.json parsing and label-addressed widgets (see gui_script.hpp).
#include "gui/gui_script.hpp"

#include <imgui_stdlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "weft/errors.hpp"

namespace weft::gui {

std::string ScriptedWidgets::visibleLabel(const char* label) {
  std::string s(label);
  auto p = s.find("##");
  return p == std::string::npos ? s : s.substr(0, p);
}

void ScriptedWidgets::requestClick(const std::string& label) {
  clearRequest();
  m_request = Request::Click;
  m_label = label;
}

void ScriptedWidgets::requestSet(const std::string& label, const nlohmann::json& value) {
  clearRequest();
  m_request = Request::Set;
  m_label = label;
  m_value = value;
}

void ScriptedWidgets::clearRequest() {
  m_request = Request::None;
  m_label.clear();
  m_value = nullptr;
  m_seen = m_seenDisabled = m_done = false;
  m_invalid.clear();
}

void ScriptedWidgets::beginFrame() { m_seen = m_seenDisabled = false; }

ScriptedWidgets::Outcome ScriptedWidgets::outcome() const {
  if (m_request == Request::None) return Outcome::Pending;
  if (!m_invalid.empty()) return Outcome::Invalid;
  if (m_done) return Outcome::Done;
  if (m_seenDisabled) return Outcome::Disabled;
  if (!m_seen) return Outcome::Unseen;
  return Outcome::Pending;
}

bool ScriptedWidgets::matches(const char* label, Request kind, bool enabled) {
  if (m_request != kind || m_done || !m_invalid.empty()) return false;
  if (visibleLabel(label) != m_label) return false;
  if (!enabled) {
    m_seenDisabled = true;
    return false;
  }
  m_seen = true;
  return true;
}

namespace {
bool jsonNumber(const nlohmann::json& v, double& out) {
  if (v.is_number()) {
    out = v.get<double>();
    return std::isfinite(out);
  }
  if (v.is_string()) {
    try {
      size_t used = 0;
      out = std::stod(v.get<std::string>(), &used);
      return used == v.get<std::string>().size() && std::isfinite(out);
    } catch (...) {
      return false;
    }
  }
  if (v.is_boolean()) {
    out = v.get<bool>() ? 1 : 0;
    return true;
  }
  return false;
}
}  // namespace

bool ScriptedWidgets::button(const char* label, bool enabled, const ImVec2& size, bool primary) {
  bool scripted = matches(label, Request::Click, enabled);
  ImGui::BeginDisabled(!enabled);
  if (primary) {
    ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.16f, 0.45f, 0.78f, 1.0f));
    ImGui::PushStyleColor(ImGuiCol_ButtonHovered, ImVec4(0.22f, 0.53f, 0.88f, 1.0f));
    ImGui::PushStyleColor(ImGuiCol_ButtonActive, ImVec4(0.12f, 0.38f, 0.68f, 1.0f));
  }
  bool clicked = ImGui::Button(label, size);
  if (primary) ImGui::PopStyleColor(3);
  ImGui::EndDisabled();
  if (scripted) {
    done();
    return true;
  }
  return clicked && enabled;
}

bool ScriptedWidgets::inputDouble(const char* label, double* v, double step, const char* format, bool enabled) {
  bool scripted = false;
  if (matches(label, Request::Set, enabled)) {
    double x = 0;
    if (jsonNumber(m_value, x)) {
      *v = x;
      done();
      scripted = true;
    } else {
      invalid("'" + m_label + "' expects a number, got " + m_value.dump());
    }
  }
  ImGui::BeginDisabled(!enabled);
  bool changed = ImGui::InputDouble(label, v, step, step * 10, format);
  ImGui::EndDisabled();
  return changed || scripted;
}

bool ScriptedWidgets::inputInt(const char* label, int* v, bool enabled, int lo, int hi) {
  bool scripted = false;
  if (matches(label, Request::Set, enabled)) {
    double x = 0;
    if (jsonNumber(m_value, x) && x == std::floor(x) && std::abs(x) < 1e9 && (x < lo || x > hi)) {
      invalid("'" + m_label + "' must be between " + std::to_string(lo) + " and " + std::to_string(hi) + ", got " +
              m_value.dump());
    } else if (jsonNumber(m_value, x) && x == std::floor(x) && std::abs(x) < 1e9) {
      *v = static_cast<int>(x);
      done();
      scripted = true;
    } else {
      invalid("'" + m_label + "' expects a whole number, got " + m_value.dump());
    }
  }
  ImGui::BeginDisabled(!enabled);
  bool changed = ImGui::InputInt(label, v);
  ImGui::EndDisabled();
  return changed || scripted;
}

bool ScriptedWidgets::inputText(const char* label, std::string* text, bool enabled, const char* hint) {
  bool scripted = false;
  if (matches(label, Request::Set, enabled)) {
    if (m_value.is_string()) *text = m_value.get<std::string>();
    else if (m_value.is_number()) *text = m_value.dump();
    else {
      invalid("'" + m_label + "' expects text, got " + m_value.dump());
      return false;
    }
    done();
    scripted = true;
  }
  ImGui::BeginDisabled(!enabled);
  bool changed = hint ? ImGui::InputTextWithHint(label, hint, text) : ImGui::InputText(label, text);
  ImGui::EndDisabled();
  return changed || scripted;
}

bool ScriptedWidgets::checkbox(const char* label, bool* v, bool enabled) {
  bool scripted = false;
  if (matches(label, Request::Set, enabled)) {
    if (m_value.is_boolean()) *v = m_value.get<bool>();
    else if (m_value == "true" || m_value == "on" || m_value == 1) *v = true;
    else if (m_value == "false" || m_value == "off" || m_value == 0) *v = false;
    else {
      invalid("'" + m_label + "' expects true or false, got " + m_value.dump());
      return false;
    }
    done();
    scripted = true;
  }
  ImGui::BeginDisabled(!enabled);
  bool changed = ImGui::Checkbox(label, v);
  ImGui::EndDisabled();
  return changed || scripted;
}

bool ScriptedWidgets::combo(const char* label, int* index, const std::vector<std::string>& items, bool enabled) {
  bool scripted = false;
  if (matches(label, Request::Set, enabled)) {
    std::string want = m_value.is_string() ? m_value.get<std::string>() : m_value.dump();
    int found = -1;
    for (size_t i = 0; i < items.size(); ++i)
      if (items[i] == want) found = static_cast<int>(i);
    if (found < 0) {
      // case-insensitive second chance ("distance" for "Distance")
      for (size_t i = 0; i < items.size(); ++i) {
        std::string a = items[i], b = want;
        for (auto& c : a) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        for (auto& c : b) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (a == b) found = static_cast<int>(i);
      }
    }
    if (found < 0) {
      std::string list;
      for (auto& s : items) list += (list.empty() ? "" : ", ") + s;
      invalid("'" + m_label + "' has no item " + m_value.dump() + " (items: " + list + ")");
      return false;
    }
    *index = found;
    done();
    scripted = true;
  }
  ImGui::BeginDisabled(!enabled);
  bool changed = false;
  const char* preview = (*index >= 0 && *index < (int)items.size()) ? items[*index].c_str() : "";
  if (ImGui::BeginCombo(label, preview)) {
    for (size_t i = 0; i < items.size(); ++i) {
      bool selected = (int)i == *index;
      if (ImGui::Selectable(items[i].c_str(), selected)) {
        *index = static_cast<int>(i);
        changed = true;
      }
      if (selected) ImGui::SetItemDefaultFocus();
    }
    ImGui::EndCombo();
  }
  ImGui::EndDisabled();
  return changed || scripted;
}

bool ScriptedWidgets::sliderFloat(const char* label, float* v, float lo, float hi, const char* format, bool enabled) {
  bool scripted = false;
  if (matches(label, Request::Set, enabled)) {
    double x = 0;
    if (jsonNumber(m_value, x)) {
      *v = static_cast<float>(std::clamp(x, double(lo), double(hi)));
      done();
      scripted = true;
    } else {
      invalid("'" + m_label + "' expects a number, got " + m_value.dump());
    }
  }
  ImGui::BeginDisabled(!enabled);
  bool changed = ImGui::SliderFloat(label, v, lo, hi, format);
  ImGui::EndDisabled();
  return changed || scripted;
}

}  // namespace weft::gui
