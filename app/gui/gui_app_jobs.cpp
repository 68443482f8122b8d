// The desktop UI's jobs: load the inputs, the built-in target, generate a graph, design, load a
// design, fabrication, guide, and the over/under edits with undo. Each runs on a worker (Job,
// gui_jobs.hpp) with a copy of the options taken when it starts; poll() adopts the result.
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
#include "weft/stage_list.hpp"
#include "weft/file_util.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/camera.hpp"
#include "weft/render/render_design.hpp"
#include "weft/resolution.hpp"

#include "gui/gui_widgets.hpp"

namespace weft::gui {
namespace fs = std::filesystem;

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
    o.stages = stages.empty() ? parseStageList(m_stagesText, "Stages") : stages;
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
    ensureOutputDir(dir);  // before the nesting (seconds to minutes), not after it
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

}  // namespace weft::gui
