// The weft desktop application: panels, jobs and viewport (see gui_app.hpp for the layout).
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

namespace weft::gui {
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// 1. Look
// ---------------------------------------------------------------------------------------------

namespace {
const ImVec4 kAccent(0.28f, 0.60f, 0.95f, 1.0f);
const ImVec4 kMuted(0.60f, 0.63f, 0.68f, 1.0f);
const ImVec4 kWarn(0.96f, 0.72f, 0.30f, 1.0f);
const ImVec4 kError(0.95f, 0.42f, 0.40f, 1.0f);
const ImVec4 kGood(0.45f, 0.82f, 0.52f, 1.0f);
ImFont* g_boldFont = nullptr;

const char* kFontPaths[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                            "/usr/share/fonts/TTF/DejaVuSans.ttf"};
const char* kBoldFontPaths[] = {"/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
                                "/usr/share/fonts/TTF/DejaVuSans-Bold.ttf"};

void helpMarker(const char* text) {
  if (ImGui::IsItemHovered()) {
    ImGui::BeginTooltip();
    ImGui::PushTextWrapPos(ImGui::GetFontSize() * 30);
    ImGui::TextUnformatted(text);
    ImGui::PopTextWrapPos();
    ImGui::EndTooltip();
  }
}

void sectionLabel(const char* text) {
  ImGui::Spacing();
  ImGui::PushStyleColor(ImGuiCol_Text, kMuted);
  ImGui::TextUnformatted(text);
  ImGui::PopStyleColor();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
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
// 2. State and jobs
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

namespace {
// Reads the target and, with a graph, makes the topology design (stage "none") for a preview.
struct Loaded {
  std::shared_ptr<TriangleMesh> target;
  std::shared_ptr<Design> design;
};
Loaded loadTopology(const DesignOptions& base, Job& job) {
  Loaded l;
  if (base.targetPath.empty()) throw InputError("Model: give a target OBJ");
  job.report("load", -1, "reading " + base.targetPath);
  l.target = std::make_shared<TriangleMesh>(readSurfaceObj(base.targetPath));
  if (!base.graphPath.empty()) {
    DesignOptions o = base;
    o.stages = {"none"};
    DesignRun run = runDesign(o, &job);
    l.design = std::make_shared<Design>(std::move(run.design));
  }
  return l;
}

std::set<std::string> parseStagesText(const std::string& text) {
  std::set<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    if (item == "all") {
      out.insert({"1", "2", "3", "flip"});
      continue;
    }
    if (item == "I") item = "1";
    if (item == "II") item = "2";
    if (item == "III") item = "3";
    if (item != "1" && item != "2" && item != "3" && item != "flip" && item != "none")
      throw InputError("Stages: unknown stage '" + item + "' (use 1,2,3,flip, all or none)");
    out.insert(item);
  }
  if (out.empty()) throw InputError("Stages: empty list (use 1,2,3,flip, all or none)");
  return out;
}

double maxExtent(const TriangleMesh& m) {
  if (m.V.rows() == 0) return 1;
  return (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).maxCoeff();
}
}  // namespace

void GuiApp::startLoad() {
  DesignOptions o = m_options;
  start("Load model", [this, o](Job& job) -> Job::Apply {
    Loaded l = loadTopology(o, job);
    return [this, l, o] {
      m_target = l.target;
      m_convergence.clear();
      m_stageReports.clear();
      m_designSavedPath.clear();
      setDesign(l.design);
      m_designGraphPath = o.graphPath;
      if (!l.design) {
        m_spacing = 0.25 * maxExtent(*l.target);
        m_modelSummary = std::to_string(l.target->F.rows()) + " triangles, no graph yet";
      }
    };
  });
}

void GuiApp::startBuiltinTarget() {
  std::string name = builtinTargetNames()[m_builtin];
  std::string dir = m_outDir;
  start("Built-in target", [this, name, dir](Job& job) -> Job::Apply {
    job.report("target", -1, "making the built-in " + name);
    auto mesh = std::make_shared<TriangleMesh>(makeBuiltinTarget(name));
    ensureOutputDir(dir);
    std::string path = dir + "/target.obj";
    writeSurfaceObj(*mesh, path);
    return [this, mesh, path, name] {
      m_options.targetPath = path;
      m_options.graphPath.clear();
      m_target = mesh;
      m_spacing = name == "ellipsoid" ? 0.5 : 0.25 * maxExtent(*mesh);
      m_convergence.clear();
      m_stageReports.clear();
      setDesign(nullptr);
      m_modelSummary = "built-in " + name + ": " + std::to_string(mesh->F.rows()) + " triangles";
    };
  });
}

void GuiApp::startGenerateGraph() {
  DesignOptions o = m_options;
  AutoGraphOptions go;
  go.pattern = m_pattern == 0 ? WeavePattern::Triaxial : WeavePattern::Biaxial;
  go.spacing = m_spacing;
  std::string dir = m_outDir;
  start("Generate graph", [this, o, go, dir](Job& job) mutable -> Job::Apply {
    if (o.targetPath.empty()) throw InputError("Model: load a target or use the built-in one first");
    if (!(go.spacing > 0)) throw InputError("Spacing: must be positive");
    job.report("graph", -1, "reading the target");
    TriangleMesh target = readSurfaceObj(o.targetPath);
    go.sourceName = o.targetPath;
    job.report("graph", -1, std::string("remeshing, ") + weavePatternName(go.pattern) + " graph");
    AutoGraphResult g = generateWeaveGraph(target, go);
    if (job.cancelled()) throw Cancelled();
    ensureOutputDir(dir);
    std::string graphPath = dir + "/graph.obj";
    writeGraphObj(g.graph, graphPath);
    o.graphPath = graphPath;
    Loaded l = loadTopology(o, job);
    AutoGraphStats st = g.stats;
    return [this, l, graphPath, st] {
      m_options.graphPath = graphPath;
      m_target = l.target;
      m_convergence.clear();
      m_stageReports.clear();
      m_designSavedPath.clear();
      setDesign(l.design);
      m_designGraphPath = graphPath;
      log(0, "graph: " + std::to_string(st.crossings) + " crossings, " + std::to_string(st.ribbons) + " ribbons, " +
                 std::to_string(st.singularities) + " singularities -> " + graphPath);
    };
  });
}

void GuiApp::startDesign(const std::set<std::string>& stages, bool warm) {
  DesignOptions o = m_options;
  try {
    o.stages = stages.empty() ? parseStagesText(m_stagesText) : stages;
    o.featureCrossings = parseCrossingIds(m_featuresText, "Feature crossings");
  } catch (const InputError& e) {
    log(2, e.what());
    m_failure = e.what();
    return;
  }
  if (warm) o.initDesign = m_designSavedPath;
  std::string dir = m_outDir + "/design";
  m_liveRows = 0;
  m_liveFrames = 0;
  start("Run design", [this, o, dir](Job& job) -> Job::Apply {
    if (o.targetPath.empty() || o.graphPath.empty())
      throw InputError("Model: load a target and a graph (or generate one) first");
    DesignOptions live = o;
    live.onIteration = [&job](const ConvergenceRow& row) { job.addRow(row); };
    auto run = std::make_shared<DesignRun>(runDesign(live, &job));
    job.report("write", -1, "writing " + dir);
    writeDesignOutputs(*run, dir);
    bool cancelled = job.cancelled();
    std::string graphPath = o.graphPath;
    return [this, run, dir, cancelled, graphPath] {
      m_target = run->target;
      m_convergence = run->convergence;
      m_stageReports = {run->stage1, run->stage2, run->stage3, run->flip};
      m_lastRunSeconds = run->totalSeconds;
      setDesign(std::make_shared<Design>(run->design));
      m_designGraphPath = graphPath;
      m_designSavedPath = dir + "/design.json";
      auto sf = run->design.metrics.find("sim_fit");
      log(cancelled ? 1 : 0, std::string(cancelled ? "design (cancelled, partial result)" : "design") +
                                 ": sim_fit " + fmt("%.4f", sf == run->design.metrics.end() ? 0.0 : sf->second) +
                                 " -> " + dir);
    };
  });
}

void GuiApp::startLoadDesign(const std::string& path) {
  start("Load design", [this, path](Job& job) -> Job::Apply {
    job.report("load", -1, "reading " + path);
    auto d = std::make_shared<Design>(loadDesign(path));
    std::shared_ptr<TriangleMesh> target;
    std::string targetPath;
    std::error_code ec;
    for (fs::path cand : {fs::path(d->inputs.target), fs::path(path).parent_path() / d->inputs.target})
      if (!d->inputs.target.empty() && fs::is_regular_file(cand, ec)) {
        targetPath = cand.string();
        break;
      }
    if (!targetPath.empty()) target = std::make_shared<TriangleMesh>(readSurfaceObj(targetPath));
    std::string graphPath;
    for (fs::path cand : {fs::path(d->inputs.graph), fs::path(path).parent_path() / d->inputs.graph})
      if (!d->inputs.graph.empty() && fs::is_regular_file(cand, ec)) {
        graphPath = cand.string();
        break;
      }
    return [this, d, target, targetPath, graphPath, path] {
      m_target = target;
      if (!targetPath.empty()) m_options.targetPath = targetPath;
      if (!graphPath.empty()) m_options.graphPath = graphPath;
      m_options.resolution = d->resolution;
      m_autoResolution = false;  // keep the loaded design's resolution
      m_convergence.clear();
      m_stageReports.clear();
      setDesign(d);
      m_designGraphPath = graphPath;
      m_designSavedPath = path;
      if (!target) log(1, "design loaded without its target surface (distance colours unavailable)");
    };
  });
}

void GuiApp::startFab(bool templates) {
  if (!m_design) return;
  auto design = m_design;
  fab::FabOptions fo = m_fabOptions;
  fo.paper = m_paper == 0 ? "a4" : "letter";
  fo.marks = m_marks == 0 ? fab::MarkStyle::Holes : fab::MarkStyle::Dots;
  std::string dir = m_outDir + "/fab";
  start(templates ? "Export templates" : "Export cut plan", [this, design, fo, dir, templates](Job& job) mutable -> Job::Apply {
    fo.progress = [&job](double f, const std::string& step) {
      job.report("fab", f, step);
      return !job.cancelled();
    };
    auto result = std::make_shared<fab::FabResult>(fab::runFab(*design, fo));
    if (result->status == "cancelled") throw Cancelled();
    if (result->status != "ok") throw std::runtime_error("fab " + result->status + ": " + result->message);
    job.report("fab", -1, "writing " + dir);
    fo.progress = nullptr;
    std::vector<std::string> files = fab::writeFabOutputs(*result, *design, fo, dir);
    std::string paper = fo.paper;
    return [this, result, files, dir, templates, paper] {
      m_fab = result;
      m_sheet = 0;
      m_lastExports = files;
      m_bottomTab = 1;
      for (const auto& w : result->warnings) log(1, "fab: " + w);
      log(0, std::to_string(result->pieces.size()) + " pieces on " + std::to_string(result->sheets.size()) +
                 " sheets, " + fmt("%.1f%% utilisation", 100 * result->utilisation) + " -> " + dir +
                 (templates ? "/templates-" + paper + ".pdf" : "/cutplan.pdf"));
    };
  });
}

void GuiApp::startGuide() {
  if (!m_design) return;
  auto design = m_design;
  std::string saved = m_designSavedPath;
  std::string out = m_outDir;
  start("Export guide", [this, design, saved, out](Job& job) -> Job::Apply {
    std::string designPath = saved;
    if (designPath.empty()) {
      ensureOutputDir(out + "/design");
      designPath = out + "/design/design.json";
      saveDesign(*design, designPath);
    }
    ensureOutputDir(out);
    std::vector<std::string> args = {"guide", designPath, "--out", out + "/guide"};
    std::error_code ec;
    if (fs::is_regular_file(out + "/fab/fab_report.json", ec)) {
      args.push_back("--fab");
      args.push_back(out + "/fab");
    }
    job.report("guide", -1, "rendering the step images (weft guide)");
    runSelf(job, args, out + "/guide.log");
    return [this, out, designPath] {
      m_designSavedPath = designPath;
      log(0, "guide -> " + out + "/guide/guide.pdf");
    };
  });
}

namespace {
int separatingCount(const Design& d) {
  int n = 0;
  for (const auto& c : d.crossings) n += c.separationForce > 0;
  return n;
}
double simFitOf(const Design& d) {
  auto it = d.metrics.find("sim_fit");
  return it == d.metrics.end() ? -1.0 : it->second;
}
std::string ribbonLabelOf(const Design& d, int ribbonId) {
  for (const auto& r : d.ribbons)
    if (r.id == ribbonId) return r.label;
  return "R?";
}
// "R3 over R5" for crossing index c
std::string overUnderText(const Design& d, int c) {
  const DesignCrossing& x = d.crossings[c];
  std::string a = ribbonLabelOf(d, x.ribbonA), b = ribbonLabelOf(d, x.ribbonB);
  if (x.type == 0) return a + " / " + b + " (passthrough)";
  return x.type > 0 ? a + " over " + b : b + " over " + a;
}
}  // namespace

void GuiApp::flipCrossing(int id) {
  if (!m_design) throw InputError("flip_crossing: no design loaded");
  if (id < 0 || id >= (int)m_design->crossings.size())
    throw InputError("flip_crossing: no crossing " + std::to_string(id) + " (the design has " +
                     std::to_string(m_design->crossings.size()) + ")");
  m_selectedCrossing = id;
  startFlip({id});
}

void GuiApp::startFlip(const std::vector<int>& ids) {
  if (ids.empty()) return;
  const std::string title = ids.size() == 1 ? "Flip crossing " + std::to_string(ids[0]) : "Flip crossings";
  startCrossingEdit(
      title,
      [ids](const Design& d, const DesignEditInputs& in, Job& job) { return flipCrossingsAndSolve(d, ids, in, &job); },
      [this](const Design& before, const CrossingEditResult& res) {
        std::string was, list;
        if (res.flipped.size() == 1 && res.flipped[0] < (int)before.crossings.size())
          was = " (" + overUnderText(before, res.flipped[0]) + " -> " + overUnderText(res.design, res.flipped[0]) + ")";
        for (int c : res.flipped) list += (list.empty() ? "" : ", ") + std::to_string(c);
        return "flipped crossing " + list + was + ": " + res.status + ", sim_fit " + fmt("%.4f", m_lastFlip.simFitBefore) +
               " -> " + fmt("%.4f", m_lastFlip.simFitAfter) + ", separating crossings " +
               std::to_string(m_lastFlip.separatingBefore) + " -> " + std::to_string(res.separating);
      });
}

void GuiApp::startFlipSeparating() {
  startCrossingEdit(
      "Flip separating crossings",
      [](const Design& d, const DesignEditInputs& in, Job& job) { return flipSeparatingCrossings(d, in, &job); },
      [this](const Design&, const CrossingEditResult& res) {
        return "flip separating crossings: " + res.status + ", sim_fit " + fmt("%.4f", m_lastFlip.simFitAfter);
      });
}

void GuiApp::startCrossingEdit(const std::string& title, CrossingEdit edit, CrossingEditLog describe) {
  if (!m_design || busy()) return;
  if (!designIsEditable(*m_design)) {
    std::string msg = "flip: the design has no optimised state (run stage I first)";
    log(2, msg);
    m_failure = msg;
    return;
  }
  auto before = m_design;
  DesignEditInputs in;
  in.graphPath = m_designGraphPath;
  in.target = m_target;
  in.threads = m_options.threads;
  std::string dir = m_outDir + "/design";
  start(title, [this, before, in, dir, edit, describe](Job& job) -> Job::Apply {
    auto res = std::make_shared<CrossingEditResult>(edit(*before, in, job));
    job.report("write", -1, "writing " + dir + "/design.json");
    ensureOutputDir(dir);
    saveDesign(res->design, dir + "/design.json");
    return [this, before, res, dir, describe] {
      setDesign(std::make_shared<Design>(res->design));
      m_designSavedPath = dir + "/design.json";
      if (!res->flipped.empty()) m_undoDesign = before;
      m_lastFlip = FlipInfo{res->flipped, res->converged, res->status, simFitOf(*before), simFitOf(res->design),
                            separatingCount(*before), res->separating, res->seconds};
      m_hasLastFlip = true;
      log(res->converged ? 0 : 1, describe(*before, *res));
    };
  });
}

void GuiApp::undoFlip() {
  if (!m_undoDesign || busy()) return;
  auto d = m_undoDesign;
  std::string dir = m_outDir + "/design";
  start("Undo flip", [this, d, dir](Job&) -> Job::Apply {
    ensureOutputDir(dir);
    saveDesign(*d, dir + "/design.json");
    return [this, d, dir] {
      FlipInfo undone = m_lastFlip;
      setDesign(d);
      m_designSavedPath = dir + "/design.json";
      std::string ids;
      for (int c : undone.crossings) ids += (ids.empty() ? "" : ", ") + std::to_string(c);
      log(0, "undid the flip of crossing " + ids + " (sim_fit " + fmt("%.4f", simFitOf(*d)) + ")");
    };
  });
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
// 3. Panels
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
  if (m_widgets.inputInt("Resolution", &m_options.resolution, idle)) m_autoResolution = false;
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

// ---------------------------------------------------------------------------------------------
// 4. View, plots, status
// ---------------------------------------------------------------------------------------------

void GuiApp::renderViewport(int width, int height) {
  const double aspect = double(width) / height;
  render::Image img;
  const double t0 = nowSeconds();
  static const render::ColorMode modes[] = {render::ColorMode::Ribbon, render::ColorMode::Distance,
                                            render::ColorMode::Force};
  auto zoomCamera = [&](render::Camera c, double diag) {
    Eigen::Vector3d d = c.eye - c.target;
    double dist = d.norm() / std::max(0.05f, m_zoom);
    c.eye = c.target + d.normalized() * dist;
    c.nearPlane = std::max(dist - diag * 1.5, dist * 0.02);
    c.farPlane = dist + diag * 3;
    return c;
  };
  render::ViewDirection dir = render::orbitView(m_azimuth, m_elevation);
  if (m_design && m_geometry) {
    render::DesignRenderOptions o;
    o.width = width;
    o.height = height;
    o.samples = m_dragging ? 1 : 4;
    o.color = modes[m_colorMode];
    if (o.color == render::ColorMode::Distance && !m_target) o.color = render::ColorMode::Ribbon;
    o.target = m_target.get();
    o.showTarget = m_showTarget && m_target;
    o.ribbonLabels = m_labels;
    o.legend = true;
    o.readDepth = !m_dragging;  // for picking crossings (hidden ones are not pickable)
    std::vector<Eigen::Vector3d> pts = m_geometry->allPoints();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    o.camera = zoomCamera(render::designCamera(*m_geometry, dir, aspect, o.color, o.legend), (hi - lo).norm());
    img = render::renderDesign(*m_renderer, *m_design, o, &m_viewStats);
    m_viewCamera = *o.camera;
    m_viewHasCamera = true;
    m_viewDepth = img.depth;
    m_viewDepthW = img.width;
    m_viewDepthH = img.height;
  } else if (m_target) {
    m_viewHasCamera = false;
    render::Scene scene;
    render::MeshBuffer mesh = render::targetMesh(*m_target, Eigen::Vector4f(0.78f, 0.80f, 0.84f, 1.0f));
    mesh.translucent = false;
    mesh.castsShadow = true;
    scene.meshes.push_back(std::move(mesh));
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < m_target->V.rows(); ++i) pts.push_back(m_target->V.row(i).transpose());
    double diag = boundingBoxDiagonal(m_target->V);
    render::RenderSettings rs;
    rs.width = width;
    rs.height = height;
    rs.samples = m_dragging ? 1 : 4;
    rs.readDepth = false;
    img = m_renderer->render(scene, zoomCamera(render::fitCamera(pts, dir, aspect), diag), rs);
  } else {
    return;
  }
  m_viewTexture.upload(img.pixels.data(), img.width, img.height);
  m_viewMs = 1000 * (nowSeconds() - t0);
  m_viewDirty = false;
}

namespace {
constexpr float kPickRadius = 10.0f;  // pixels
}

int GuiApp::pickCrossing(float vx, float vy, float vw, float vh) const {
  if (!m_design || !m_viewHasCamera || vw < 1 || vh < 1) return -1;
  const int w = (int)vw, h = (int)vh;
  const double tol = m_geometry ? std::max(2 * m_geometry->thickness, 0.3 * m_geometry->meanWidth) : 0.0;
  int best = -1;
  double bestD2 = double(kPickRadius) * kPickRadius;
  for (size_t c = 0; c < m_design->crossings.size(); ++c) {
    Eigen::Vector2d px;
    double depth;
    if (!m_viewCamera.project(m_design->crossings[c].position, w, h, px, depth)) continue;
    double d2 = (px - Eigen::Vector2d(vx, vy)).squaredNorm();
    if (d2 > bestD2) continue;
    // visible: the rendered surface around it is not much nearer than the crossing itself
    if (!m_viewDepth.empty() && m_viewDepthW > 2 && m_viewDepthH > 2) {
      int x = (int)std::floor(px.x() * m_viewDepthW / vw), y = (int)std::floor(px.y() * m_viewDepthH / vh);
      if (x < 1 || y < 1 || x >= m_viewDepthW - 1 || y >= m_viewDepthH - 1) continue;
      double pointDist = m_viewCamera.linearDepth(depth), farthest = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          float d = m_viewDepth[size_t(y + dy) * m_viewDepthW + (x + dx)];
          farthest = std::max(farthest, d >= 1.0f ? 1e300 : m_viewCamera.linearDepth(d));
        }
      if (farthest < pointDist - tol) continue;
    }
    best = (int)c;
    bestD2 = d2;
  }
  return best;
}

void GuiApp::drawViewPanel(const ImVec2& size) {
  ImGui::BeginChild("##view", size, true, ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
  // toolbar
  ImGui::AlignTextToFramePadding();
  if (g_boldFont) ImGui::PushFont(g_boldFont);
  ImGui::TextUnformatted("View");
  if (g_boldFont) ImGui::PopFont();
  ImGui::SameLine(0, 16);
  static const std::vector<std::string> colorModes = {"Ribbon", "Distance", "Force"};
  ImGui::SetNextItemWidth(120);
  if (m_widgets.combo("Colour", &m_colorMode, colorModes)) m_viewDirty = true;
  ImGui::SameLine();
  if (m_widgets.checkbox("Show target", &m_showTarget)) m_viewDirty = true;
  ImGui::SameLine();
  if (m_widgets.checkbox("Labels", &m_labels)) m_viewDirty = true;
  ImGui::SameLine(0, 16);
  struct Named {
    const char* name;
    float az, el;
  };
  for (const Named& v : {Named{"Front", 0, 0}, Named{"Side", 90, 0}, Named{"Top", 0, 89}, Named{"Iso", 45, 30}}) {
    if (m_widgets.button(v.name)) {
      m_azimuth = v.az;
      m_elevation = v.el;
      m_zoom = 1;
      m_viewDirty = true;
    }
    ImGui::SameLine();
  }
  // the orbit sliders wrap to a second row when the view is narrow
  if (ImGui::GetContentRegionAvail().x > 470) ImGui::SameLine(0, 16);
  else ImGui::NewLine();
  ImGui::SetNextItemWidth(110);
  if (m_widgets.sliderFloat("Azimuth", &m_azimuth, -180, 180, "%.0f deg")) m_viewDirty = true;
  ImGui::SameLine();
  ImGui::SetNextItemWidth(100);
  if (m_widgets.sliderFloat("Elevation", &m_elevation, -89, 89, "%.0f deg")) m_viewDirty = true;
  ImGui::SameLine();
  ImGui::SetNextItemWidth(90);
  if (m_widgets.sliderFloat("Zoom", &m_zoom, 0.3f, 6.0f, "%.2fx")) m_viewDirty = true;
  // over/under: flips of the current design
  const bool editable = m_design && designIsEditable(*m_design);
  if (m_widgets.button("Flip separating crossings", !busy() && editable)) startFlipSeparating();
  helpMarker("Greedy flipping (the design's flip stage): flip the most separating crossing, re-solve, keep the flip "
             "only if the total separation force drops; repeat.");
  ImGui::SameLine();
  if (m_widgets.button("Undo flip", !busy() && m_undoDesign != nullptr)) undoFlip();
  helpMarker("Restore the design from before the last flip.");
  ImGui::SameLine(0, 14);
  {
    std::string line;
    if (!m_design) line = "";
    else if (!editable) line = "Run stage I to flip crossings by clicking them.";
    else if (m_hasLastFlip) {
      std::string ids;
      for (int c : m_lastFlip.crossings) ids += (ids.empty() ? "#" : ", #") + std::to_string(c);
      if (ids.empty()) ids = "nothing flipped";
      line = "Last flip " + ids + ": " + (m_lastFlip.converged ? "converged" : "NOT converged") + ", sim_fit " +
             fmt("%.4f", m_lastFlip.simFitBefore) + " -> " + fmt("%.4f", m_lastFlip.simFitAfter) + ", separating " +
             std::to_string(m_lastFlip.separatingBefore) + " -> " + std::to_string(m_lastFlip.separatingAfter);
    } else
      line = "Click a crossing to flip its over/under (Colour: Force shows the separating ones).";
    ImGui::AlignTextToFramePadding();
    ImGui::TextColored(m_hasLastFlip && !m_lastFlip.converged ? kWarn : kMuted, "%s", line.c_str());
  }

  ImVec2 avail = ImGui::GetContentRegionAvail();
  avail.x = std::max(avail.x, 64.0f);
  avail.y = std::max(avail.y, 64.0f);
  ImVec2 p0 = ImGui::GetCursorScreenPos();
  m_viewPos = p0;
  m_viewSize = avail;
  const bool released = ImGui::InvisibleButton("##viewport", avail);
  const bool hovered = ImGui::IsItemHovered(), active = ImGui::IsItemActive();
  if (ImGui::IsItemActivated()) m_pressDragged = false;
  ImGuiIO& io = ImGui::GetIO();
  bool wasDragging = m_dragging;
  m_dragging = active && (io.MouseDelta.x != 0 || io.MouseDelta.y != 0 || m_dragging) && ImGui::IsMouseDragging(0);
  if (m_dragging) m_pressDragged = true;
  // crossing under the mouse (not while orbiting); a click (press and release without orbiting) flips it
  m_hoverCrossing = -1;
  if (hovered && !m_dragging && m_design && m_viewTexture.valid())
    m_hoverCrossing = pickCrossing(io.MousePos.x - p0.x, io.MousePos.y - p0.y, avail.x, avail.y);
  if (released && !m_pressDragged && m_hoverCrossing >= 0) {
    m_selectedCrossing = m_hoverCrossing;
    if (busy()) log(1, "busy: wait for " + busyTitle() + " to finish before flipping");
    else if (!designIsEditable(*m_design)) log(1, "run stage I first: a topology design has no equilibrium to re-solve");
    else startFlip({m_design->crossings[m_hoverCrossing].id});
  }
  if (m_dragging) {
    m_azimuth = std::fmod(m_azimuth - io.MouseDelta.x * 0.4f + 540.0f, 360.0f) - 180.0f;
    m_elevation = std::clamp(m_elevation + io.MouseDelta.y * 0.4f, -89.0f, 89.0f);
    m_viewDirty = true;
  }
  if (wasDragging && !m_dragging) m_viewDirty = true;  // full quality after the drag
  if (hovered && io.MouseWheel != 0) {
    m_zoom = std::clamp(m_zoom * std::pow(1.12f, io.MouseWheel), 0.3f, 6.0f);
    m_viewDirty = true;
  }
  if (hovered && m_hoverCrossing < 0 && ImGui::IsMouseDoubleClicked(0)) {
    m_zoom = 1;
    m_viewDirty = true;
  }
  const float scale = m_dragging ? 0.5f : 1.0f;
  int w = std::max(16, int(avail.x * scale)), h = std::max(16, int(avail.y * scale));
  if ((m_design || m_target) && (m_viewDirty || w != m_viewTexture.width() || h != m_viewTexture.height()))
    renderViewport(w, h);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  ImVec2 p1(p0.x + avail.x, p0.y + avail.y);
  if ((m_design || m_target) && m_viewTexture.valid()) {
    dl->AddImage(m_viewTexture.id(), p0, p1);
  } else {
    dl->AddRectFilledMultiColor(p0, p1, IM_COL32(52, 56, 64, 255), IM_COL32(52, 56, 64, 255),
                                IM_COL32(30, 32, 37, 255), IM_COL32(30, 32, 37, 255));
    const char* msg = "No model yet: load a target and a graph, or use the built-in target.";
    ImVec2 ts = ImGui::CalcTextSize(msg);
    dl->AddText(ImVec2(p0.x + (avail.x - ts.x) * 0.5f, p0.y + (avail.y - ts.y) * 0.5f),
                ImGui::GetColorU32(kMuted), msg);
  }
  // hovered / selected crossing rings, and what the hovered one is
  if (m_design && m_viewHasCamera && !m_dragging) {
    auto ring = [&](int c, ImU32 col, float r) {
      Eigen::Vector2d px;
      double depth;
      if (c < 0 || c >= (int)m_design->crossings.size()) return;
      if (!m_viewCamera.project(m_design->crossings[c].position, (int)avail.x, (int)avail.y, px, depth)) return;
      ImVec2 at(p0.x + float(px.x()), p0.y + float(px.y()));
      dl->AddCircle(at, r + 1.5f, IM_COL32(0, 0, 0, 200), 24, 4.0f);
      dl->AddCircle(at, r, col, 24, 2.0f);
    };
    ring(m_selectedCrossing, ImGui::GetColorU32(kAccent), 9);
    ring(m_hoverCrossing, IM_COL32(255, 255, 255, 255), 12);
    if (m_hoverCrossing >= 0) {
      const DesignCrossing& c = m_design->crossings[m_hoverCrossing];
      ImGui::BeginTooltip();
      ImGui::Text("Crossing %d: %s", c.id, overUnderText(*m_design, m_hoverCrossing).c_str());
      if (c.separationForce != 0)
        ImGui::TextColored(c.separationForce > 0 ? kWarn : kMuted, "separation force f_n %.3g (%s)", c.separationForce,
                           c.separationForce > 0 ? "pulling apart" : "pressed together");
      else
        ImGui::TextColored(kMuted, "separation force: not computed (boundary crossing or topology design)");
      ImGui::TextColored(kMuted, "%s", designIsEditable(*m_design) ? "click: flip over/under and re-solve"
                                                                  : "run stage I to flip crossings");
      ImGui::EndTooltip();
    }
  }
  if (m_design || m_target) {
    char info[160];
    std::snprintf(info, sizeof info, "drag: orbit   wheel: zoom   click a crossing: flip   double-click: reset   |   %.0f ms",
                  m_viewMs);
    ImVec2 ts = ImGui::CalcTextSize(info);
    dl->AddText(ImVec2(p1.x - ts.x - 10, p0.y + 8), IM_COL32(70, 74, 82, 255), info);
  }
  ImGui::EndChild();
}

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
