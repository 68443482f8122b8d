// Small shared pieces of the desktop UI's files (gui_app*.cpp, gui_panels.cpp, gui_viewport.cpp,
// gui_plots.cpp): the palette, the bold font, tooltip and section-label widgets, number formatting
// and a few read-outs of a Design. Internal header of app/gui.
#pragma once
#include <imgui.h>

#include <cstdio>
#include <string>

#include "weft/design.hpp"

namespace weft::gui {

inline const ImVec4 kAccent(0.28f, 0.60f, 0.95f, 1.0f);
inline const ImVec4 kMuted(0.60f, 0.63f, 0.68f, 1.0f);
inline const ImVec4 kWarn(0.96f, 0.72f, 0.30f, 1.0f);
inline const ImVec4 kError(0.95f, 0.42f, 0.40f, 1.0f);
inline const ImVec4 kGood(0.45f, 0.82f, 0.52f, 1.0f);
// The bold UI font (nullptr until applyWeftStyle() found one).
inline ImFont* g_boldFont = nullptr;

// Tooltip on the last item.
inline void helpMarker(const char* text) {
  if (ImGui::IsItemHovered()) {
    ImGui::BeginTooltip();
    ImGui::PushTextWrapPos(ImGui::GetFontSize() * 30);
    ImGui::TextUnformatted(text);
    ImGui::PopTextWrapPos();
    ImGui::EndTooltip();
  }
}

inline void sectionLabel(const char* text) {
  ImGui::Spacing();
  ImGui::PushStyleColor(ImGuiCol_Text, kMuted);
  ImGui::TextUnformatted(text);
  ImGui::PopStyleColor();
}

// printf-style formatting of one number.
inline std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

inline int separatingCount(const Design& d) {
  int n = 0;
  for (const auto& c : d.crossings) n += c.separationForce > 0;
  return n;
}
inline double simFitOf(const Design& d) {
  auto it = d.metrics.find("sim_fit");
  return it == d.metrics.end() ? -1.0 : it->second;
}
inline std::string ribbonLabelOf(const Design& d, int ribbonId) {
  for (const auto& r : d.ribbons)
    if (r.id == ribbonId) return r.label;
  return "R?";
}
// "R3 over R5" for crossing index c
inline std::string overUnderText(const Design& d, int c) {
  const DesignCrossing& x = d.crossings[c];
  std::string a = ribbonLabelOf(d, x.ribbonA), b = ribbonLabelOf(d, x.ribbonB);
  if (x.type == 0) return a + " / " + b + " (passthrough)";
  return x.type > 0 ? a + " over " + b : b + " over " + a;
}

}  // namespace weft::gui
