// The weft desktop application: look, state, the frame layout and the state dump (see gui_app.hpp
// for the files of the other parts).
// Units: model units for the design (as the CLI's bare numbers), millimetres where a label says
// "(mm)"; angles in degrees in the view controls.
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
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// 1. Look
// ---------------------------------------------------------------------------------------------

namespace {
const char* kFontPaths[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                            "/usr/share/fonts/TTF/DejaVuSans.ttf"};
const char* kBoldFontPaths[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
                                "/usr/share/fonts/TTF/DejaVuSans-Bold.ttf"};
}  // namespace

void applyWeftStyle() {
  ImGuiIO& io = ImGui::GetIO();
  io.Fonts->Clear();
  ImFont* regular = nullptr;
  for (const char* p : kFontPaths)
    if (!regular && fs::exists(p)) regular = io.Fonts->AddFontFromFileTTF(p, 15.0f);
  if (!regular) io.Fonts->AddFontDefault();
  for (const char* p : kBoldFontPaths)
    if (!g_boldFont && regular && fs::exists(p)) g_boldFont = io.Fonts->AddFontFromFileTTF(p, 15.0f);

  ImGui::StyleColorsDark();
  ImGuiStyle& s = ImGui::GetStyle();
  s.WindowRounding = 0;
  s.ChildRounding = 6;
  s.FrameRounding = 4;
  s.GrabRounding = 4;
  s.PopupRounding = 4;
  s.TabRounding = 4;
  s.ScrollbarRounding = 6;
  s.WindowBorderSize = 0;
  s.ChildBorderSize = 1;
  s.FrameBorderSize = 0;
  s.WindowPadding = ImVec2(12, 10);
  s.FramePadding = ImVec2(8, 5);
  s.ItemSpacing = ImVec2(8, 7);
  s.ItemInnerSpacing = ImVec2(6, 5);
  s.ScrollbarSize = 12;
  s.GrabMinSize = 10;
  ImVec4* c = s.Colors;
  c[ImGuiCol_Text] = ImVec4(0.90f, 0.91f, 0.93f, 1);
  c[ImGuiCol_TextDisabled] = ImVec4(0.46f, 0.48f, 0.52f, 1);
  c[ImGuiCol_WindowBg] = ImVec4(0.105f, 0.112f, 0.128f, 1);
  c[ImGuiCol_ChildBg] = ImVec4(0.135f, 0.143f, 0.162f, 1);
  c[ImGuiCol_PopupBg] = ImVec4(0.15f, 0.16f, 0.18f, 0.98f);
  c[ImGuiCol_Border] = ImVec4(0.22f, 0.23f, 0.26f, 1);
  c[ImGuiCol_FrameBg] = ImVec4(0.19f, 0.20f, 0.23f, 1);
  c[ImGuiCol_FrameBgHovered] = ImVec4(0.24f, 0.26f, 0.30f, 1);
  c[ImGuiCol_FrameBgActive] = ImVec4(0.27f, 0.30f, 0.35f, 1);
  c[ImGuiCol_TitleBg] = c[ImGuiCol_TitleBgActive] = ImVec4(0.10f, 0.11f, 0.12f, 1);
  c[ImGuiCol_Header] = ImVec4(0.19f, 0.21f, 0.25f, 1);
  c[ImGuiCol_HeaderHovered] = ImVec4(0.24f, 0.27f, 0.32f, 1);
  c[ImGuiCol_HeaderActive] = ImVec4(0.26f, 0.30f, 0.36f, 1);
  c[ImGuiCol_Button] = ImVec4(0.23f, 0.25f, 0.29f, 1);
  c[ImGuiCol_ButtonHovered] = ImVec4(0.29f, 0.32f, 0.37f, 1);
  c[ImGuiCol_ButtonActive] = ImVec4(0.33f, 0.37f, 0.43f, 1);
  c[ImGuiCol_CheckMark] = kAccent;
  c[ImGuiCol_SliderGrab] = kAccent;
  c[ImGuiCol_SliderGrabActive] = ImVec4(0.40f, 0.68f, 1.0f, 1);
  c[ImGuiCol_PlotHistogram] = kAccent;
  c[ImGuiCol_Tab] = ImVec4(0.16f, 0.17f, 0.20f, 1);
  c[ImGuiCol_TabHovered] = ImVec4(0.27f, 0.30f, 0.36f, 1);
  c[ImGuiCol_TabActive] = ImVec4(0.22f, 0.25f, 0.30f, 1);
  c[ImGuiCol_Separator] = ImVec4(0.22f, 0.23f, 0.26f, 1);
  c[ImGuiCol_TableHeaderBg] = ImVec4(0.17f, 0.18f, 0.21f, 1);
  c[ImGuiCol_TableRowBgAlt] = ImVec4(1, 1, 1, 0.025f);
}

// ---------------------------------------------------------------------------------------------
// 2. State (the jobs are in gui_app_jobs.cpp)
// ---------------------------------------------------------------------------------------------

GuiApp::GuiApp(render::GlBackend& backend) : m_backend(backend), m_t0(nowSeconds()) {
  m_renderer = std::make_unique<render::Renderer>(m_backend);
  m_outDir = (fs::current_path() / "weft-gui").string();
  m_options.stages = {"1", "2"};
  m_options.resolution = 10;
  m_accuracy = kDefaultAccuracy;
  log(0, "weft desktop UI, GL " + m_renderer->glVersion() + " (" + m_backend.name() + ")");
}

GuiApp::~GuiApp() { m_job.reset(); }

void GuiApp::log(int level, const std::string& text) {
  m_log.push_back({nowSeconds() - m_t0, level, text});
  if (m_log.size() > 500) m_log.erase(m_log.begin());
}

std::string GuiApp::takeFailure() {
  std::string f;
  f.swap(m_failure);
  return f;
}

void GuiApp::start(const std::string& title, Job::Work work) {
  if (m_job) return;
  log(0, title + "...");
  m_job = std::make_unique<Job>(title, std::move(work));
}

void GuiApp::poll() {
  if (!m_job || !m_job->finished()) return;
  std::string message;
  std::string title = m_job->title();
  double secs = m_job->status().seconds;
  std::vector<ConvergenceRow> live = m_job->rows();
  if (!live.empty()) m_liveRows = live.size();
  Job::Outcome o = m_job->finish(message);
  m_job.reset();
  // the live rows carry the sim_fit the pipeline evaluated for the plot; keep it in the final plot
  if (o == Job::Outcome::Ok && !live.empty() && live.size() == m_convergence.size())
    for (size_t i = 0; i < live.size(); ++i)
      if (!(m_convergence[i].simFit > 0) && live[i].simFit > 0) m_convergence[i].simFit = live[i].simFit;
  if (o == Job::Outcome::Ok) log(0, title + ": done in " + fmt("%.1f s", secs));
  else if (o == Job::Outcome::Cancelled) log(1, title + ": cancelled");
  else {
    log(2, title + " failed: " + message);
    m_failure = title + " failed: " + message;
  }
}

void GuiApp::setDesign(std::shared_ptr<const Design> design) {
  m_design = std::move(design);
  m_geometry.reset();
  if (m_design && !m_design->ribbons.empty())
    m_geometry = std::make_unique<render::DesignGeometry>(render::buildDesignGeometry(*m_design));
  m_viewDirty = true;
  m_fab.reset();
  m_undoDesign.reset();
  m_hasLastFlip = false;
  m_hoverCrossing = -1;
  if (!m_design || m_selectedCrossing >= (int)m_design->crossings.size()) m_selectedCrossing = -1;
  if (m_design) {
    std::ostringstream s;
    s << m_design->ribbons.size() << " ribbons, " << m_design->crossings.size() << " crossings, stage "
      << m_design->stage;
    m_modelSummary = s.str();
  }
}

void GuiApp::setOutputDir(const std::string& dir) {
  if (dir.empty()) throw InputError("output: empty folder name");
  m_outDir = fs::absolute(dir).string();
  log(0, "output folder " + m_outDir);
}

void GuiApp::loadInputs(const std::string& target, const std::string& graph) {
  m_options.targetPath = target;
  m_options.graphPath = graph;
  startLoad();
}

void GuiApp::loadDesignFile(const std::string& path) {
  m_designPathInput = path;
  startLoadDesign(path);
}

nlohmann::json GuiApp::stateJson() const {
  nlohmann::json j;
  j["busy"] = busy();
  j["job"] = busyTitle();
  j["output"] = m_outDir;
  j["design_saved_path"] = m_designSavedPath;
  if (m_design) {
    nlohmann::json d;
    d["stage"] = m_design->stage;
    d["crossings"] = m_design->crossings.size();
    d["ribbons"] = m_design->ribbons.size();
    d["editable"] = designIsEditable(*m_design);
    d["sim_fit"] = simFitOf(*m_design);
    d["separating"] = separatingCount(*m_design);
    nlohmann::json types = nlohmann::json::array();
    for (const auto& c : m_design->crossings) types.push_back(c.type);
    d["crossing_types"] = types;
    j["design"] = d;
  }
  j["view"] = {{"x", m_viewPos.x}, {"y", m_viewPos.y}, {"width", m_viewSize.x}, {"height", m_viewSize.y}};
  // projected crossings (UI pixels) and whether each is visible in the last render
  nlohmann::json proj = nlohmann::json::array();
  if (m_design && m_viewHasCamera && m_viewSize.x > 0) {
    const int vw = (int)m_viewSize.x, vh = (int)m_viewSize.y;
    for (size_t c = 0; c < m_design->crossings.size(); ++c) {
      Eigen::Vector2d px;
      double depth;
      if (!m_viewCamera.project(m_design->crossings[c].position, vw, vh, px, depth)) continue;
      int picked = pickCrossing(float(px.x()), float(px.y()), float(vw), float(vh));
      proj.push_back({{"id", m_design->crossings[c].id}, {"x", m_viewPos.x + px.x()}, {"y", m_viewPos.y + px.y()},
                      {"pickable", picked == (int)c}});
    }
  }
  j["view"]["crossings"] = proj;
  j["hover_crossing"] = m_hoverCrossing;
  j["selected_crossing"] = m_selectedCrossing;
  j["undo_available"] = m_undoDesign != nullptr;
  if (m_hasLastFlip)
    j["last_flip"] = {{"crossings", m_lastFlip.crossings}, {"converged", m_lastFlip.converged},
                      {"status", m_lastFlip.status},     {"sim_fit_before", m_lastFlip.simFitBefore},
                      {"sim_fit", m_lastFlip.simFitAfter}, {"separating_before", m_lastFlip.separatingBefore},
                      {"separating", m_lastFlip.separatingAfter}, {"seconds", m_lastFlip.seconds}};
  size_t simFitPoints = 0;
  for (const auto& r : m_convergence) simFitPoints += r.simFit > 0;
  j["plot"] = {{"rows", m_convergence.size()}, {"sim_fit_points", simFitPoints}, {"live_rows", m_liveRows},
               {"live_frames", m_liveFrames}};
  if (m_fab) j["fab"] = {{"pieces", m_fab->pieces.size()}, {"sheets", m_fab->sheets.size()}};
  return j;
}

// ---------------------------------------------------------------------------------------------
// 3. The frame: layout of the panels (gui_panels.cpp), the view (gui_viewport.cpp) and the
//    bottom tabs; the top bar
// ---------------------------------------------------------------------------------------------

void GuiApp::draw() {
  ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(io.DisplaySize);
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
  ImGui::Begin("weft##main", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoBringToFrontOnFocus | ImGuiWindowFlags_NoScrollbar);
  ImGui::PopStyleVar();

  const float topH = 44, statusH = 28, sideW = std::min(430.0f, io.DisplaySize.x * 0.38f);
  drawTopBar(topH);
  const float bodyH = io.DisplaySize.y - topH - statusH;

  // Left column: scrolling Model / Parameters / Fabrication, and the Run panel pinned below.
  const float runH = 185 + (m_stageReports.empty() ? 0.0f : 30.0f + 24.0f * std::count_if(m_stageReports.begin(), m_stageReports.end(), [](const StageReport& r) { return r.ran; }));
  ImGui::SetCursorPos(ImVec2(8, topH));
  ImGui::BeginChild("##sidebar", ImVec2(sideW, bodyH - runH - 16), true);
  ImGui::PushItemWidth(-175);
  ImGui::SetNextItemOpen(true, ImGuiCond_Once);
  if (ImGui::CollapsingHeader("Model")) drawModelPanel();
  ImGui::SetNextItemOpen(true, ImGuiCond_Once);
  if (ImGui::CollapsingHeader("Parameters")) drawParametersPanel();
  ImGui::SetNextItemOpen(true, ImGuiCond_Once);
  if (ImGui::CollapsingHeader("Fabrication")) drawFabPanel();
  ImGui::PopItemWidth();
  ImGui::EndChild();
  ImGui::SetCursorPos(ImVec2(8, topH + bodyH - runH - 8));
  ImGui::BeginChild("##run", ImVec2(sideW, runH), true, ImGuiWindowFlags_NoScrollbar);
  if (g_boldFont) ImGui::PushFont(g_boldFont);
  ImGui::TextUnformatted("Run");
  if (g_boldFont) ImGui::PopFont();
  drawRunPanel();
  ImGui::EndChild();

  const float rightX = sideW + 16, rightW = io.DisplaySize.x - rightX - 8;
  const float bottomH = std::max(180.0f, bodyH * 0.27f);
  ImGui::SetCursorPos(ImVec2(rightX, topH));
  drawViewPanel(ImVec2(rightW, bodyH - bottomH - 16));
  ImGui::SetCursorPos(ImVec2(rightX, topH + bodyH - bottomH - 8));
  drawBottomTabs(ImVec2(rightW, bottomH));

  ImGui::SetCursorPos(ImVec2(0, io.DisplaySize.y - statusH));
  drawStatusBar(statusH);
  ImGui::End();
}

void GuiApp::drawTopBar(float height) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  ImVec2 p = ImGui::GetWindowPos();
  float w = ImGui::GetWindowWidth();
  dl->AddRectFilled(p, ImVec2(p.x + w, p.y + height - 6), ImGui::GetColorU32(ImVec4(0.085f, 0.09f, 0.105f, 1)));
  // logo: three interlaced bands
  float cx = p.x + 24, cy = p.y + (height - 6) * 0.5f;
  ImU32 cols[3] = {IM_COL32(235, 110, 80, 255), IM_COL32(90, 170, 240, 255), IM_COL32(120, 210, 140, 255)};
  for (int k = 0; k < 3; ++k) {
    float a = k * 3.14159f / 3;
    ImVec2 d(std::cos(a) * 11, std::sin(a) * 11);
    dl->AddLine(ImVec2(cx - d.x, cy - d.y), ImVec2(cx + d.x, cy + d.y), cols[k], 4.5f);
  }
  ImGui::SetCursorPos(ImVec2(44, (height - 6) * 0.5f - 9));
  if (g_boldFont) ImGui::PushFont(g_boldFont);
  ImGui::TextUnformatted("weft");
  if (g_boldFont) ImGui::PopFont();
  ImGui::SameLine();
  ImGui::PushStyleColor(ImGuiCol_Text, kMuted);
  ImGui::TextUnformatted("  woven surfaces from flat curved ribbons");
  ImGui::PopStyleColor();
  ImGui::SameLine(w - 560);
  ImGui::AlignTextToFramePadding();
  ImGui::TextUnformatted("Output folder");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(430);
  std::string out = m_outDir;
  if (m_widgets.inputText("##Output folder", &out, !busy())) m_outDir = out;
  helpMarker("Where generated inputs, design/, fab/ and guide/ are written.");
}

}  // namespace weft::gui
