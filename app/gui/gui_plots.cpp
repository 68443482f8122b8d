// The desktop UI's plots: the convergence plot (objective per iteration by stage, live during a
// run) and the sheet preview of the last fabrication.
#include "gui/gui_app.hpp"

#include <imgui.h>
#include <imgui_internal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "weft/auto_graph.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/design_edit.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/camera.hpp"
#include "weft/render/render_design.hpp"
#include "weft/resolution.hpp"

#include "gui/gui_widgets.hpp"

namespace weft::gui {

namespace {
// "stage 2, phase 1" / "stage 1 joint" for a convergence row
std::string stageCaption(const ConvergenceRow& r) {
  std::string t = "stage " + r.stage;
  if (r.phase.empty()) return t;
  bool digits = r.phase.find_first_not_of("0123456789") == std::string::npos;
  return t + (digits ? ", phase " : " ") + r.phase;
}
}  // namespace

void GuiApp::drawConvergencePlot(const ImVec2& size) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  ImVec2 p0 = ImGui::GetCursorScreenPos(), p1(p0.x + size.x, p0.y + size.y);
  ImGui::InvisibleButton("##plot", size);
  dl->AddRectFilled(p0, p1, IM_COL32(24, 26, 30, 255), 4);
  if (m_job) {
    // live: the rows the pipeline reports per iteration (DesignOptions::onIteration)
    std::vector<ConvergenceRow> rows = m_job->rows();
    if (!rows.empty()) {
      ++m_liveFrames;
      drawRows(rows, p0, p1, true);
      return;
    }
  }
  if (m_convergence.empty() && m_job) {
    // live: the gradient norm that stage I reports through Progress
    auto tr = m_job->trace();
    if (tr.size() >= 2) {
      double lo = 1e300, hi = -1e300, tmax = tr.back().first;
      for (auto& t : tr) lo = std::min(lo, std::log10(t.second)), hi = std::max(hi, std::log10(t.second));
      lo = std::floor(lo);
      hi = std::max(std::ceil(hi), lo + 1);
      const float left = p0.x + 56, right = p1.x - 20, top = p0.y + 26, bottom = p1.y - 26;
      for (int e = (int)lo; e <= (int)hi; ++e) {
        float y = bottom - (bottom - top) * float((e - lo) / (hi - lo));
        dl->AddLine(ImVec2(left, y), ImVec2(right, y), IM_COL32(255, 255, 255, 18));
        char lab[16];
        std::snprintf(lab, sizeof lab, "1e%d", e);
        dl->AddText(ImVec2(p0.x + 10, y - 8), IM_COL32(150, 155, 165, 255), lab);
      }
      std::vector<ImVec2> pts;
      for (auto& t : tr)
        pts.push_back(ImVec2(left + (right - left) * float(t.first / std::max(tmax, 1e-9)),
                             bottom - (bottom - top) * float((std::log10(t.second) - lo) / (hi - lo))));
      dl->AddPolyline(pts.data(), (int)pts.size(), IM_COL32(90, 170, 240, 255), 0, 2.0f);
      dl->AddText(ImVec2(left, p0.y + 6), IM_COL32(210, 212, 218, 255),
                  "live: stage I gradient norm |g| (all objective terms are plotted when the run ends)");
      dl->AddText(ImVec2(left, bottom + 6), IM_COL32(150, 155, 165, 255), "seconds");
      return;
    }
  }
  if (m_convergence.empty()) {
    const char* msg = busy() ? "Running: waiting for the first iteration."
                             : "Run design to see the objective terms per iteration.";
    ImVec2 ts = ImGui::CalcTextSize(msg);
    dl->AddText(ImVec2(p0.x + (size.x - ts.x) * 0.5f, p0.y + (size.y - ts.y) * 0.5f), ImGui::GetColorU32(kMuted), msg);
    return;
  }
  drawRows(m_convergence, p0, p1, false);
}

void GuiApp::drawRows(const std::vector<ConvergenceRow>& rows, const ImVec2& p0, const ImVec2& p1, bool live) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  struct Series {
    const char* name;
    double ConvergenceRow::*field;
    ImU32 color;
  };
  const Series series[] = {{"objective", &ConvergenceRow::objective, IM_COL32(240, 240, 245, 255)},
                           {"elastic", &ConvergenceRow::elastic, IM_COL32(235, 120, 90, 255)},
                           {"target", &ConvergenceRow::target, IM_COL32(90, 170, 240, 255)},
                           {"regularization", &ConvergenceRow::regularization, IM_COL32(200, 150, 240, 255)},
                           {"smoothing", &ConvergenceRow::smoothing, IM_COL32(240, 200, 90, 255)},
                           {"contact", &ConvergenceRow::contact, IM_COL32(120, 210, 140, 255)},
                           {"sim_fit", &ConvergenceRow::simFit, IM_COL32(255, 110, 170, 255)}};
  double lo = 1e300, hi = -1e300;
  std::vector<bool> present;
  for (const Series& s : series) {
    bool any = false;
    for (const auto& r : rows) {
      double v = r.*(s.field);
      if (v > 0 && std::isfinite(v)) {
        lo = std::min(lo, std::log10(v));
        hi = std::max(hi, std::log10(v));
        any = true;
      }
    }
    present.push_back(any);
  }
  if (!(hi >= lo)) return;
  lo = std::floor(lo);
  hi = std::ceil(hi);
  if (hi - lo < 1) hi = lo + 1;
  const float left = p0.x + 56, right = p1.x - 150, top = p0.y + 12, bottom = p1.y - 26;
  const int n = (int)rows.size();
  auto X = [&](int i) { return left + (right - left) * (n > 1 ? float(i) / (n - 1) : 0.5f); };
  auto Y = [&](double v) { return bottom - (bottom - top) * float((std::log10(v) - lo) / (hi - lo)); };
  for (int e = (int)lo; e <= (int)hi; ++e) {
    float y = bottom - (bottom - top) * float((e - lo) / (hi - lo));
    dl->AddLine(ImVec2(left, y), ImVec2(right, y), IM_COL32(255, 255, 255, 18));
    char lab[16];
    std::snprintf(lab, sizeof lab, "1e%d", e);
    dl->AddText(ImVec2(p0.x + 10, y - 8), IM_COL32(150, 155, 165, 255), lab);
  }
  // stage boundaries
  for (int i = 1; i < n; ++i)
    if (rows[i].stage != rows[i - 1].stage || rows[i].phase != rows[i - 1].phase) {
      dl->AddLine(ImVec2(X(i), top), ImVec2(X(i), bottom), IM_COL32(255, 255, 255, 40));
      std::string t = stageCaption(rows[i]);
      dl->AddText(ImVec2(X(i) + 3, top), IM_COL32(150, 155, 165, 255), t.c_str());
    }
  if (n > 0) {
    std::string t = stageCaption(rows[0]);
    dl->AddText(ImVec2(left + 3, top), IM_COL32(150, 155, 165, 255), t.c_str());
  }
  dl->AddText(ImVec2(left, bottom + 6), IM_COL32(150, 155, 165, 255),
              live ? "iteration   (live; sim_fit sampled twice a second)" : "iteration");
  char cnt[32];
  std::snprintf(cnt, sizeof cnt, "%d", n);
  dl->AddText(ImVec2(right - ImGui::CalcTextSize(cnt).x, bottom + 6), IM_COL32(150, 155, 165, 255), cnt);
  float ly = top;
  for (size_t k = 0; k < std::size(series); ++k) {
    if (!present[k]) continue;
    const Series& s = series[k];
    std::vector<ImVec2> pts;
    for (int i = 0; i < n; ++i) {
      double v = rows[i].*(s.field);
      if (v > 0 && std::isfinite(v)) pts.push_back(ImVec2(X(i), Y(v)));
    }
    if (pts.size() == 1) dl->AddCircleFilled(pts[0], 3, s.color);
    else dl->AddPolyline(pts.data(), (int)pts.size(), s.color, 0, k == 0 ? 2.2f : 1.5f);
    dl->AddRectFilled(ImVec2(right + 16, ly + 4), ImVec2(right + 28, ly + 14), s.color, 2);
    dl->AddText(ImVec2(right + 34, ly), IM_COL32(210, 212, 218, 255), s.name);
    ly += 18;
  }
}

void GuiApp::drawSheetPreview(const ImVec2& size) {
  if (!m_fab || m_fab->sheets.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, kMuted);
    ImGui::TextUnformatted("Export a cut plan to preview the sheets here.");
    ImGui::PopStyleColor();
    return;
  }
  const fab::FabResult& r = *m_fab;
  int nSheets = (int)r.sheets.size();
  m_sheet = std::clamp(m_sheet, 0, nSheets - 1);
  ImGui::SetNextItemWidth(160);
  int shown = m_sheet + 1;
  if (ImGui::SliderInt("Sheet", &shown, 1, nSheets, ("%d of " + std::to_string(nSheets)).c_str())) m_sheet = shown - 1;
  const fab::SheetInfo& sheet = r.sheets[m_sheet];
  ImGui::SameLine();
  ImGui::Text("%zu pieces, %.0f%% used   |   %zu files written", sheet.pieces.size(), 100 * sheet.utilisation,
              m_lastExports.size());
  ImVec2 avail = ImGui::GetContentRegionAvail();
  avail.y = std::min(avail.y, size.y);
  double sc = std::min((avail.x - 20) / r.bedWidth, (avail.y - 10) / r.bedHeight);
  if (!(sc > 0)) return;
  ImVec2 p0 = ImGui::GetCursorScreenPos();
  p0.x += 10;
  ImDrawList* dl = ImGui::GetWindowDrawList();
  auto S = [&](const fab::Vec2& v) { return ImVec2(p0.x + float(v.x * sc), p0.y + float((r.bedHeight - v.y) * sc)); };
  ImVec2 a = S({0, 0}), b = S({r.bedWidth, r.bedHeight});
  dl->AddRectFilled(ImVec2(a.x, b.y), ImVec2(b.x, a.y), IM_COL32(236, 226, 204, 255), 2);
  ImVec2 ma = S({r.margin, r.margin}), mb = S({r.bedWidth - r.margin, r.bedHeight - r.margin});
  dl->AddRect(ImVec2(ma.x, mb.y), ImVec2(mb.x, ma.y), IM_COL32(180, 160, 120, 255), 0, 0, 1);
  static const ImU32 palette[] = {IM_COL32(200, 60, 50, 255), IM_COL32(40, 100, 190, 255), IM_COL32(40, 150, 80, 255),
                                  IM_COL32(170, 90, 170, 255), IM_COL32(200, 130, 30, 255), IM_COL32(30, 150, 160, 255)};
  for (int pi : sheet.pieces) {
    const fab::Piece& piece = r.pieces[pi];
    std::vector<ImVec2> pts;
    for (const auto& v : piece.placedOutline) pts.push_back(S(v));
    if (pts.size() >= 2)
      dl->AddPolyline(pts.data(), (int)pts.size(), palette[piece.ribbon % 6], ImDrawFlags_Closed, 1.2f);
  }
  ImGui::Dummy(ImVec2(avail.x, float(r.bedHeight * sc) + 4));
}

}  // namespace weft::gui
