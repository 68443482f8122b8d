// The weft desktop application (Dear ImGui 1.86): panels, state, background jobs, 3D viewport.
//
// Files:
//   gui_app.cpp       look (fonts, colours), state, the frame layout and top bar, the state dump
//   gui_app_jobs.cpp  jobs: load, built-in target, graph, design, load design, fab, guide, flips
//   gui_panels.cpp    panels: Model, Parameters, Run, Fabrication (left column), the bottom tabs
//                     (convergence plot, sheets, log) and the status bar
//   gui_viewport.cpp  View: viewport, orbit/zoom, colour modes, crossing picking, over/under flips
//   gui_plots.cpp     the convergence plot (live during a run) and the sheet preview
//   gui_widgets.hpp   palette and small widgets shared by them
// The UI edits weft::DesignOptions and weft::fab::FabOptions directly (STYLE.md: the UI edits the
// same struct the CLI fills); a job receives a copy taken when it starts. All GL work (viewport
// renders through weft::render::Renderer) happens on the UI thread, in the context that draws the
// UI; workers never touch GL (the guide runs as a child `weft guide` process).
// gui_main.cpp drives this class from a GLFW window or headless through OSMesa, and runs scripts.
#pragma once
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "gui/gui_jobs.hpp"
#include "gui/gui_script.hpp"
#include "gui/imgui_gl_renderer.hpp"
#include "weft/design_edit.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/fab/fab.hpp"
#include "weft/render/design_scene.hpp"
#include "weft/render/render_design.hpp"
#include "weft/render/gl_backend.hpp"
#include "weft/render/renderer.hpp"

namespace weft::gui {

struct GuiArgs {
  bool headless = false;
  std::string script;      // UI.json
  std::string screenshot;  // PNG written after the script (or the first frames)
  int width = 1600, height = 1000;
};

// `weft gui`: returns the exit code. Throws InputError for script errors (exit 2).
int runGui(const GuiArgs& args);

// Fonts and colours; call once after ImGui::CreateContext.
void applyWeftStyle();

class GuiApp {
 public:
  explicit GuiApp(render::GlBackend& backend);
  ~GuiApp();

  void poll();  // hands over finished jobs (UI thread, before draw)
  void draw();  // one frame of the whole UI (between ImGui::NewFrame and ImGui::Render)
  bool busy() const { return m_job != nullptr; }
  std::string busyTitle() const { return m_job ? m_job->title() : ""; }
  ScriptedWidgets& widgets() { return m_widgets; }

  // Script actions that are not widgets.
  void loadInputs(const std::string& target, const std::string& graph);
  void loadDesignFile(const std::string& path);
  void setOutputDir(const std::string& dir);
  // Flips crossing `id` and re-solves the equilibrium (a background job), as a click on it does.
  void flipCrossing(int id);
  int hoveredCrossing() const { return m_hoverCrossing; }
  // UI state as JSON for scripted tests (dump_state): design, crossing types, view rectangle and
  // projected crossings, hover/selection, last flip, convergence plot data.
  nlohmann::json stateJson() const;
  // The message of a job that failed since the last call ("" if none).
  std::string takeFailure();

 private:
  struct LogLine {
    double time;
    int level;  // 0 info, 1 warning, 2 error
    std::string text;
  };
  void log(int level, const std::string& text);
  void start(const std::string& title, Job::Work work);

  // jobs
  void startLoad();
  void startBuiltinTarget();
  void startGenerateGraph();
  // stages: empty = the Stages field; warm = start from the current design (DesignOptions::initDesign)
  void startDesign(const std::set<std::string>& stages = {}, bool warm = false);
  void startLoadDesign(const std::string& path);
  void startFab(bool templates);
  void startGuide();
  // over/under edits of the current design (design_edit.hpp), undo of the last one
  void startFlip(const std::vector<int>& ids);
  void startFlipSeparating();
  // the flip jobs' shared frame: check the design is editable, run `edit` on the worker, save and
  // adopt its result (undoable), record the last-flip summary and log describe(before, result)
  using CrossingEdit = std::function<CrossingEditResult(const Design&, const DesignEditInputs&, Job&)>;
  using CrossingEditLog = std::function<std::string(const Design& before, const CrossingEditResult&)>;
  void startCrossingEdit(const std::string& title, CrossingEdit edit, CrossingEditLog describe);
  void undoFlip();
  void startSaveDesign(std::shared_ptr<const Design> design, const std::string& title);
  void setDesign(std::shared_ptr<const Design> design);
  // crossing under the viewport-local pixel (vx, vy) of a viewport of size vw x vh (-1: none):
  // the visible crossing whose projection is nearest, within kPickRadius pixels
  int pickCrossing(float vx, float vy, float vw, float vh) const;

  // panels
  void drawTopBar(float height);
  void drawModelPanel();
  void drawParametersPanel();
  void drawRunPanel();
  void drawFabPanel();
  void drawViewPanel(const ImVec2& size);
  void drawBottomTabs(const ImVec2& size);
  void drawStatusBar(float height);
  void drawConvergencePlot(const ImVec2& size);
  void drawRows(const std::vector<ConvergenceRow>& rows, const ImVec2& p0, const ImVec2& p1, bool live);
  void drawSheetPreview(const ImVec2& size);
  void renderViewport(int width, int height);

  render::GlBackend& m_backend;
  std::unique_ptr<render::Renderer> m_renderer;
  ScriptedWidgets m_widgets;
  std::unique_ptr<Job> m_job;
  std::string m_failure;
  std::vector<LogLine> m_log;
  double m_t0 = 0;

  // options (edited in place by the panels)
  DesignOptions m_options;
  std::string m_stagesText = "1,2";
  bool m_autoResolution = true;   // resolution chosen from m_options.accuracy (weft design's default)
  double m_accuracy = 5e-4;       // weft::kDefaultAccuracy
  int m_optimizerIndex = 1;       // 0 lbfgs, 1 gauss-newton (the default)
  int m_stage3Index = 0;          // 0 constrained (the default), 1 penalty
  std::string m_featuresText;     // feature crossings, comma list (DesignOptions::featureCrossings)
  fab::FabOptions m_fabOptions;
  int m_paper = 0, m_marks = 0;
  std::string m_outDir;
  std::string m_designPathInput;
  int m_builtin = 0, m_pattern = 0;
  double m_spacing = 0.5;

  // current model
  std::shared_ptr<const TriangleMesh> m_target;
  std::shared_ptr<const Design> m_design;
  std::string m_designSavedPath;  // design.json of m_design on disk ("" = not saved yet)
  std::unique_ptr<render::DesignGeometry> m_geometry;
  std::string m_modelSummary;
  std::string m_designGraphPath;   // graph OBJ of m_design (for over/under edits)
  std::vector<ConvergenceRow> m_convergence;
  size_t m_liveRows = 0;           // rows the last run reported live (DesignOptions::onIteration)
  int m_liveFrames = 0;            // frames that drew the live plot during the last run
  std::vector<StageReport> m_stageReports;  // stage1, stage2, stage3, flip of the last run
  double m_lastRunSeconds = 0;
  std::shared_ptr<const fab::FabResult> m_fab;
  int m_sheet = 0;
  std::vector<std::string> m_lastExports;

  // view
  GlTexture m_viewTexture;
  bool m_viewDirty = true;
  int m_colorMode = 0;
  bool m_showTarget = false, m_labels = false;
  float m_azimuth = 45, m_elevation = 30, m_zoom = 1;
  bool m_dragging = false;
  render::DesignRenderStats m_viewStats;
  render::Camera m_viewCamera;        // camera of the last viewport render
  std::vector<float> m_viewDepth;     // its depth image (m_viewDepthW x m_viewDepthH)
  int m_viewDepthW = 0, m_viewDepthH = 0;
  bool m_viewHasCamera = false;
  ImVec2 m_viewPos{0, 0}, m_viewSize{0, 0};  // viewport rectangle in UI pixels (last frame)
  bool m_pressDragged = false;        // the current press has orbited (not a click)
  int m_hoverCrossing = -1, m_selectedCrossing = -1;
  // the last flip: the design before it (undo) and what it did
  std::shared_ptr<const Design> m_undoDesign;
  struct FlipInfo {
    std::vector<int> crossings;
    bool converged = false;
    std::string status;
    double simFitBefore = -1, simFitAfter = -1;
    int separatingBefore = -1, separatingAfter = -1;
    double seconds = 0;
  } m_lastFlip;
  bool m_hasLastFlip = false;
  double m_viewMs = 0;
  int m_bottomTab = 0;
};

}  // namespace weft::gui
