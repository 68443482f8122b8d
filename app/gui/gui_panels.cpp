// The desktop UI's panels: Model, Parameters, Run and Fabrication (left column), the bottom tabs
// (convergence plot, sheets, log) and the status bar. They edit the options in place.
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

void GuiApp::drawModelPanel() {
  const bool idle = !busy();
  sectionLabel("Target surface and weaving graph");
  m_widgets.inputText("Target OBJ", &m_options.targetPath, idle, "target surface .obj");
  m_widgets.inputText("Graph OBJ", &m_options.graphPath, idle, "topology graph .obj (optional)");
  if (m_widgets.button("Load", idle && !m_options.targetPath.empty(), ImVec2(-1, 0))) startLoad();
  helpMarker("Reads the target and, with a graph, traces the ribbons (topology design) for a preview.");

  sectionLabel("Or generate a graph");
  m_widgets.combo("Built-in target", &m_builtin, builtinTargetNames(), idle);
  if (m_widgets.button("Use built-in target", idle, ImVec2(-1, 0))) startBuiltinTarget();
  static const std::vector<std::string> patterns = {"triaxial", "biaxial"};
  m_widgets.combo("Pattern", &m_pattern, patterns, idle);
  m_widgets.inputDouble("Spacing", &m_spacing, 0.05, "%.3f", idle);
  helpMarker("Remeshing edge length in model units; graph edges come out at about half of it.");
  if (m_widgets.button("Generate graph", idle && !m_options.targetPath.empty(), ImVec2(-1, 0))) startGenerateGraph();

  sectionLabel("Or open a design");
  m_widgets.inputText("Design file", &m_designPathInput, idle, "design.json");
  if (m_widgets.button("Load design", idle && !m_designPathInput.empty(), ImVec2(-1, 0)))
    startLoadDesign(m_designPathInput);
  if (!m_modelSummary.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, kGood);
    ImGui::TextWrapped("%s", m_modelSummary.c_str());
    ImGui::PopStyleColor();
  }
  ImGui::Spacing();
}

void GuiApp::drawParametersPanel() {
  const bool idle = !busy();
  sectionLabel("Ribbons (0 = automatic)");
  m_widgets.inputDouble("Width (mm)", &m_options.widthMm, 0.5, "%.2f", idle);
  helpMarker("Physical ribbon width. 0: a third of the median graph edge. Sets the scale when the physical size is 0.");
  m_widgets.inputDouble("Thickness (mm)", &m_options.thicknessMm, 0.1, "%.2f", idle);
  helpMarker("Physical thickness. 0: 7% of the width.");
  m_widgets.inputDouble("Physical size (mm)", &m_options.sizeMm, 10, "%.0f", idle);
  helpMarker("Size of the target's largest extent. 0: from the width in mm, else 250 mm.");
  m_widgets.checkbox("Variable width", &m_options.variableWidth, idle);
  m_widgets.inputDouble("Young's modulus (MPa)", &m_options.youngModulus, 100, "%.0f", idle);
  m_widgets.inputDouble("Poisson ratio", &m_options.poisson, 0.01, "%.2f", idle);
  sectionLabel("Weights (stage I)");
  m_widgets.inputDouble("Rest-length weight", &m_options.stage1RestLengthWeight, 0.0005, "%.4f", idle);
  helpMarker("Regularisation towards the initial rest lengths in stage I.");
  m_widgets.inputDouble("Smoothing weight", &m_options.stage1SmoothingWeight, 0.005, "%.4f", idle);
  helpMarker("Smoothness of the rest curvature along each ribbon in stage I.");
  sectionLabel("Optimisation");
  // editing the accuracy turns the automatic choice on, editing the resolution turns it off
  m_widgets.checkbox("Resolution from accuracy", &m_autoResolution, idle);
  helpMarker("Choose the lowest resolution whose predicted discretisation error (chord sag + twist) is at most the "
             "accuracy (a fraction of the bounding-box diagonal, the unit of sim_fit).");
  if (m_widgets.inputDouble("Accuracy", &m_accuracy, 5e-5, "%.1e", idle)) m_autoResolution = true;
  m_accuracy = std::clamp(m_accuracy, 1e-6, 0.1);
  // a script's out-of-range value fails (exit 2); typed values are clamped below
  if (m_widgets.inputInt("Resolution", &m_options.resolution, idle, 5, 1000)) m_autoResolution = false;
  helpMarker("Rod edges per segment between crossings (>= 5; the paper uses 20). Used when the "
             "resolution is not chosen from the accuracy.");
  m_options.accuracy = m_autoResolution ? m_accuracy : 0;
  m_widgets.combo("Stage-II optimiser", &m_optimizerIndex, {"L-BFGS", "Gauss-Newton trust region (default)"}, idle);
  helpMarker("L-BFGS (NLopt) or a trust-region Newton-CG on the Gauss-Newton Hessian of the design objective.");
  m_options.optimizer = m_optimizerIndex == 1 ? "gauss-newton" : "lbfgs";
  m_widgets.inputText("Stages", &m_stagesText, idle, "1,2,3,flip | all | none");
  helpMarker("Comma list of 1, 2, 3, flip; or all; or none (topology design only).");
  m_widgets.inputInt("Threads", &m_options.threads, idle);
  helpMarker("Worker threads; 0 = all cores.");
  m_widgets.inputDouble("Stage II budget (s)", &m_options.timeBudgetSeconds, 10, "%.0f", idle);
  m_widgets.checkbox("Fixed boundary", &m_options.fixBoundary, idle);
  helpMarker("Pin the positions of the crossings of valence < 4.");
  m_widgets.combo("Stage III", &m_stage3Index, {"Constrained (default)", "Penalty, as the authors"}, idle);
  helpMarker("Constrained: keep the stage-II objective while no interior crossing separates (augmented Lagrangian). "
             "Penalty: the authors' objective plus a contact term.");
  m_options.stage3Method = m_stage3Index == 1 ? "penalty" : "constrained";
  m_widgets.inputText("Feature crossings", &m_featuresText, idle, "e.g. 12,227");
  helpMarker("Crossing ids (as in the 3D view and the weaving guide) pulled harder to their graph nodes: the "
             "paper's feature spheres.");
  m_widgets.inputDouble("Feature weight", &m_options.featureMultiplier, 10, "%.0f", idle);
  helpMarker("How many times harder the feature crossings are pulled (the paper: 100).");
  if (m_options.resolution < 5) m_options.resolution = 5;
  m_options.youngModulus = std::max(m_options.youngModulus, 1e-6);
  m_options.poisson = std::clamp(m_options.poisson, 0.0, 0.499);
  m_options.stage1RestLengthWeight = std::max(m_options.stage1RestLengthWeight, 0.0);
  m_options.stage1SmoothingWeight = std::max(m_options.stage1SmoothingWeight, 0.0);
  m_options.timeBudgetSeconds = std::max(m_options.timeBudgetSeconds, 0.0);
  if (!(m_options.featureMultiplier >= 1e-6) || !std::isfinite(m_options.featureMultiplier)) m_options.featureMultiplier = 100;
  if (m_options.threads < 0) m_options.threads = 0;
  ImGui::Spacing();
}

void GuiApp::drawRunPanel() {
  const bool idle = !busy();
  const bool ready = !m_options.targetPath.empty() && !m_options.graphPath.empty();
  float half = (ImGui::GetContentRegionAvail().x - ImGui::GetStyle().ItemSpacing.x) * 0.5f;
  if (m_widgets.button("Run design", idle && ready, ImVec2(half, 32), true)) startDesign();
  ImGui::SameLine();
  bool cancelling = m_job && m_job->cancelled();
  if (m_widgets.button("Cancel", busy() && !cancelling, ImVec2(half, 32)) && m_job) {
    m_job->cancel();
    log(1, m_job->title() + ": cancelling...");
  }
  // per-stage runs: stage I alone, or stage II warm-started from the current optimised design
  const bool optimised = m_design && !m_designSavedPath.empty() && !m_design->p.empty();
  float third = (ImGui::GetContentRegionAvail().x - 2 * ImGui::GetStyle().ItemSpacing.x) / 3.0f;
  if (m_widgets.button("Stage I", idle && ready, ImVec2(third, 0))) startDesign({"1"});
  helpMarker("Run stage I only (joint equilibrium and design Newton).");
  ImGui::SameLine();
  if (m_widgets.button("Stage II", idle && ready && optimised, ImVec2(third, 0))) startDesign({"2"}, true);
  helpMarker("Run stage II (adjoint optimisation) starting from the current design.");
  ImGui::SameLine();
  if (m_widgets.button("Topology", idle && ready, ImVec2(third, 0))) startDesign({"none"});
  helpMarker("Ribbons and crossings only (no optimisation).");
  if (m_job) {
    Job::Status s = m_job->status();
    float frac = s.fraction >= 0 ? (float)s.fraction : (float)(0.5 + 0.5 * std::sin(s.seconds * 3.0));
    std::string overlay = s.fraction >= 0 ? fmt("%.0f%%", 100 * s.fraction) : s.phase;
    ImGui::ProgressBar(frac, ImVec2(-1, 0), overlay.c_str());
    ImGui::PushStyleColor(ImGuiCol_Text, kMuted);
    ImGui::TextWrapped("%s: %s (%.1f s)", s.phase.c_str(), s.message.c_str(), s.seconds);
    ImGui::PopStyleColor();
  } else if (!ready) {
    ImGui::PushStyleColor(ImGuiCol_Text, kMuted);
    ImGui::TextWrapped("Load a target and a graph, or use the built-in target and generate a graph.");
    ImGui::PopStyleColor();
  }
  if (!m_stageReports.empty() &&
      ImGui::BeginTable("##stages", 5, ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerH | ImGuiTableFlags_SizingStretchProp)) {
    ImGui::TableSetupColumn("stage");
    ImGui::TableSetupColumn("iter.");
    ImGui::TableSetupColumn("sim_fit");
    ImGui::TableSetupColumn("time");
    ImGui::TableSetupColumn("status");
    ImGui::TableHeadersRow();
    const char* names[] = {"I", "II", "III", "flip"};
    for (size_t k = 0; k < m_stageReports.size(); ++k) {
      const StageReport& r = m_stageReports[k];
      if (!r.ran) continue;
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextUnformatted(names[k]);
      ImGui::TableNextColumn();
      ImGui::Text("%d", r.iterations);
      ImGui::TableNextColumn();
      ImGui::Text("%.4f", r.simFit);
      ImGui::TableNextColumn();
      ImGui::Text("%.1f s", r.seconds);
      ImGui::TableNextColumn();
      ImGui::TextColored(r.converged ? kGood : kWarn, "%s", r.status.empty() ? (r.converged ? "converged" : "-") : r.status.c_str());
    }
    ImGui::EndTable();
  }
  if (m_design && m_design->metrics.count("sim_fit")) {
    ImGui::Text("sim_fit %.4f   mean_fit %.4f", m_design->metrics.at("sim_fit"),
                m_design->metrics.count("mean_fit") ? m_design->metrics.at("mean_fit") : 0.0);
    helpMarker("Largest / mean distance of the ribbon surfaces to the target, relative to the bounding-box diagonal.");
  }
  ImGui::Spacing();
}

void GuiApp::drawFabPanel() {
  const bool idle = !busy();
  sectionLabel("Laser cutter (mm)");
  m_widgets.inputDouble("Bed width (mm)", &m_fabOptions.bedWidth, 10, "%.0f", idle);
  m_widgets.inputDouble("Bed height (mm)", &m_fabOptions.bedHeight, 10, "%.0f", idle);
  m_widgets.inputDouble("Margin (mm)", &m_fabOptions.margin, 1, "%.1f", idle);
  m_widgets.inputDouble("Part spacing (mm)", &m_fabOptions.spacing, 0.5, "%.1f", idle);
  helpMarker("Minimum gap between parts; covers the kerf.");
  static const std::vector<std::string> papers = {"a4", "letter"}, marks = {"holes", "dots"};
  m_widgets.combo("Paper", &m_paper, papers, idle);
  m_widgets.combo("Crossing marks", &m_marks, marks, idle);
  m_widgets.inputDouble("Nesting budget (s)", &m_fabOptions.budgetSeconds, 5, "%.0f", idle);
  m_fabOptions.bedWidth = std::max(m_fabOptions.bedWidth, 10.0);
  m_fabOptions.bedHeight = std::max(m_fabOptions.bedHeight, 10.0);
  m_fabOptions.margin = std::max(m_fabOptions.margin, 0.0);
  m_fabOptions.spacing = std::max(m_fabOptions.spacing, 0.0);
  m_fabOptions.budgetSeconds = std::max(m_fabOptions.budgetSeconds, 1.0);
  const bool can = idle && m_design != nullptr;
  sectionLabel("Export");
  if (m_widgets.button("Export cut plan", can, ImVec2(-1, 0))) startFab(false);
  helpMarker("Splits and nests the ribbons: fab/sheet-NN.svg, cutplan.pdf, templates, fab_report.json.");
  if (m_widgets.button("Export templates", can, ImVec2(-1, 0))) startFab(true);
  helpMarker("Printable 1:1 paper templates (fab/templates-<paper>.pdf), with the cut plan.");
  if (m_widgets.button("Export guide", can, ImVec2(-1, 0))) startGuide();
  helpMarker("Step-by-step weaving guide: guide/step-NNN.png and guide/guide.pdf.");
  if (m_fab) {
    ImGui::PushStyleColor(ImGuiCol_Text, kGood);
    ImGui::TextWrapped("%zu pieces on %zu sheets, %.1f%% utilisation", m_fab->pieces.size(), m_fab->sheets.size(),
                       100 * m_fab->utilisation);
    ImGui::PopStyleColor();
  }
  ImGui::Spacing();
}

void GuiApp::drawBottomTabs(const ImVec2& size) {
  ImGui::BeginChild("##bottom", size, true, ImGuiWindowFlags_NoScrollbar);
  if (ImGui::BeginTabBar("##tabs")) {
    ImGuiTabItemFlags f0 = 0, f1 = 0;
    static int lastForced = -1;
    if (m_bottomTab != lastForced) {
      (m_bottomTab == 1 ? f1 : f0) = ImGuiTabItemFlags_SetSelected;
      lastForced = m_bottomTab;
    }
    if (ImGui::BeginTabItem("Convergence", nullptr, f0)) {
      drawConvergencePlot(ImGui::GetContentRegionAvail());
      ImGui::EndTabItem();
    }
    if (ImGui::BeginTabItem("Sheets", nullptr, f1)) {
      drawSheetPreview(ImGui::GetContentRegionAvail());
      ImGui::EndTabItem();
    }
    if (ImGui::BeginTabItem("Log")) {
      ImGui::BeginChild("##logscroll");
      for (const auto& l : m_log) {
        ImGui::TextColored(kMuted, "%7.1f s", l.time);
        ImGui::SameLine();
        ImGui::PushStyleColor(ImGuiCol_Text, l.level == 2 ? kError : l.level == 1 ? kWarn : ImVec4(0.85f, 0.86f, 0.9f, 1));
        ImGui::TextWrapped("%s", l.text.c_str());
        ImGui::PopStyleColor();
      }
      if (ImGui::GetScrollY() >= ImGui::GetScrollMaxY() - 4) ImGui::SetScrollHereY(1.0f);
      ImGui::EndChild();
      ImGui::EndTabItem();
    }
    ImGui::EndTabBar();
  }
  ImGui::EndChild();
}

void GuiApp::drawStatusBar(float height) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  ImVec2 p = ImGui::GetCursorScreenPos();
  float w = ImGui::GetWindowWidth();
  dl->AddRectFilled(p, ImVec2(p.x + w, p.y + height), IM_COL32(18, 19, 22, 255));
  ImGui::SetCursorPos(ImVec2(12, ImGui::GetCursorPosY() + 5));
  if (m_job) {
    Job::Status s = m_job->status();
    ImGui::TextColored(kAccent, "%s", m_job->title().c_str());
    ImGui::SameLine();
    ImGui::TextColored(kMuted, "%s  %.1f s", s.message.c_str(), s.seconds);
  } else if (!m_log.empty()) {
    const LogLine& l = m_log.back();
    ImGui::TextColored(l.level == 2 ? kError : l.level == 1 ? kWarn : kMuted, "%s", l.text.c_str());
  }
  std::string right = m_design ? m_modelSummary : (m_target ? "target only" : "no model");
  float tw = ImGui::CalcTextSize(right.c_str()).x;
  ImGui::SameLine(w - tw - 14);
  ImGui::TextColored(kMuted, "%s", right.c_str());
}

}  // namespace weft::gui
