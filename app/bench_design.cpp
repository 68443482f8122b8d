// `weft bench design` and `weft bench tradeoff`: the inverse-design pipeline on the reference
// models with the paper's parameters (models.json), beside the paper's Table 1 figures.

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench_suites.hpp"
#include "weft/analysis/stability.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/timing.hpp"

namespace weft::app {
namespace {
using nlohmann::json;

// The paper's parameters of one models.json entry applied to the pipeline options.
DesignOptions optionsFor(const BenchModel& m, const std::string& data, const DesignBenchArgs& a) {
  DesignOptions o;
  const std::string& name = m.name;
  o.targetPath = (std::filesystem::path(data) / name / "surface.obj").string();
  o.graphPath = (std::filesystem::path(data) / name / "graph.obj").string();
  o.resolution = a.resolution;
  o.accuracy = a.accuracy;
  o.stage1Solver = a.solver;
  o.threads = a.threads;
  o.width = m.width;
  o.thickness = m.thickness;
  o.variableWidth = m.variableWidth;
  if (o.variableWidth) {
    o.widthScale[0] = m.widthScale[0];
    o.widthScale[1] = m.widthScale[1];
  }
  o.fixBoundary = m.fixBoundary;
  if (m.hasFeatures) {
    o.featureJointWeight = m.featureJointWeight;
    o.featureMultiplier = m.featureMultiplier;
    o.featureCrossings = m.featureCrossings;
  }
  o.stages.clear();
  for (auto& s : splitList(a.stages)) {
    if (s == "all") o.stages.insert({"1", "2", "flip", "3"});
    else if (s == "paper") {
      // the paper's Table 1: stages I and II only where models.json says two_stages_only
      if (m.twoStagesOnly) o.stages.insert({"1", "2"});
      else o.stages.insert({"1", "2", "flip", "3"});
    } else if (s == "1" || s == "2" || s == "3" || s == "flip") o.stages.insert(s);
    else if (s != "none") throw InputError("--stages: unknown stage '" + s + "' (use 1,2,3,flip, all, paper or none)");
  }
  o.timeBudgetSeconds = a.timeBudget;
  o.optimizer = a.optimizer;
  if (!a.stage3Optimizer.empty()) o.stage3Optimizer = a.stage3Optimizer;
  if (!a.stage3Method.empty()) o.stage3Method = a.stage3Method;
  if (a.singleOrder) o.bothOrders = false;
  if (a.stage3Margin >= 0) o.stage3Margin = a.stage3Margin;
  if (a.stage1RestLengthWeight >= 0) o.stage1RestLengthWeight = a.stage1RestLengthWeight;
  if (a.stage1SmoothingWeight >= 0) o.stage1SmoothingWeight = a.stage1SmoothingWeight;
  o.stage2Tolerance = a.stage2Tolerance;
  if (a.refineRounds >= 0) o.refineRounds = a.refineRounds;
  if (a.refineExponent >= 0) o.refineExponent = a.refineExponent;
  if (!a.checkpointDir.empty()) {
    const std::filesystem::path dir = std::filesystem::path(a.checkpointDir) / name;
    std::filesystem::create_directories(dir);
    o.checkpointPath = (dir / "checkpoint.json").string();
    o.resume = true;
  }
  return o;
}

json runOne(const BenchModel& m, const std::string& data, const DesignBenchArgs& a) {
  DesignOptions o = optionsFor(m, data, a);
  const double cpu0 = processCpuSeconds();
  DesignRun run = runDesign(o, nullptr);
  json r = designReportJson(run);
  r["cpu_seconds"] = processCpuSeconds() - cpu0;
  r["load_average"] = loadAverage();
  r["name"] = m.name;
  r["paper_seconds"] = m.paperSeconds;
  r["paper_sim_fit"] = m.paperSimFit;
  r["peak_rss_mb"] = peakRssMb();
  r["stages_requested"] = a.stages;
  r["optimizer"] = a.optimizer;
  r["stage3_method"] = o.stage3Method;
  r["stage3_optimizer"] = o.stage3Optimizer;
  // the finished weave on its own (weft check, docs/sim.md §9.1)
  if (!run.design.x.empty()) {
    try {
      const analysis::StabilityResult st = analysis::designStability(run.design, o.graphPath, o.graphPath);
      r["stability"] = {{"verdict", st.verdict}, {"eigenvalues", st.eigenvalues}, {"relative", st.relative},
                        {"converged", st.converged}, {"seconds", st.seconds}};
    } catch (const std::exception& e) {
      r["stability"] = {{"error", e.what()}};
    }
  }
  return r;
}

std::string stageCell(const json& s) {
  if (!s.value("ran", false)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f/%.1f%s", s.value("seconds", 0.0), s.value("cpu_seconds", 0.0),
                s.value("converged", false) ? "" : "*");
  return buf;
}

}  // namespace

int runDesignBench(const DesignBenchArgs& a) {
  const std::vector<BenchModel> models = selectModels(readModelsJson(a.data), a.data, a.models);
  json out = a.record;
  out["machine"]["hardware_threads"] = std::thread::hardware_concurrency();
  out["resolution"] = a.resolution;
  out["models"] = json::array();
  std::printf("(stage cells: wall s / CPU s)\n");
  std::printf("%-26s %4s %13s %13s %13s %8s %8s %9s %9s %9s %9s %5s %10s %8s\n", "model", "res", "stage1 s", "stage2 s", "stage3 s",
              "total s", "cpu s", "paper s", "sim_fit", "paper fit", "rss MB", "sep", "lambda_min", "stable");
  for (const BenchModel& m : models) {
    const std::string& name = m.name;
    json r = runOne(m, a.data, a);
    out["models"].push_back(r);
    double paperTotal = m.paperSeconds.value("total", 0.0);
    const json st = r.value("stability", json::object());
    const double lmin = st.contains("eigenvalues") && !st["eigenvalues"].empty() ? st["eigenvalues"][0].get<double>() : 0.0;
    std::printf("%-26s %4d %13s %13s %13s %8.1f %8.1f %9.0f %9.4f %9.4f %9.0f %5d %10.3g %8s\n", name.c_str(), r.value("resolution", 0),
                stageCell(r["stage1"]).c_str(), stageCell(r["stage2"]).c_str(), stageCell(r["stage3"]).c_str(),
                r.value("total_seconds", 0.0), r.value("cpu_seconds", 0.0), paperTotal, r.value("sim_fit", 0.0),
                m.paperSimFit, r.value("peak_rss_mb", 0.0),
                r.value("separating_crossings", 0), lmin, st.value("verdict", std::string("-")).c_str());
    std::fflush(stdout);
    if (!a.out.empty()) writeFileAtomically(a.out, out.dump(1) + "\n");  // partial results survive a kill
  }
  std::printf("(sep = separating interior crossings at the end; * = not converged; this machine: %u hardware threads; the paper: 6 threads of a 64-core Threadripper 3990X)\n",
              std::thread::hardware_concurrency());
  return 0;
}

int runTradeoffBench(const DesignBenchArgs& args) {
  // the resolution x tolerance trade-off of stages I-II: without the fit refinement unless
  // --refine-rounds asks for it (its figures in README / docs/inverse.md were measured so)
  DesignBenchArgs a = args;
  if (a.refineRounds < 0) a.refineRounds = 0;
  if (splitList(a.model).size() != 1) throw InputError("--model: name one model of models.json");
  const std::vector<BenchModel> models = selectModels(readModelsJson(a.data), a.data, a.model);
  const BenchModel* m = &models.front();
  json out = a.record;
  out["model"] = a.model;
  out["runs"] = json::array();
  std::vector<std::array<double, 4>> pts;  // resolution, seconds, sim_fit, stage-II tolerance
  std::printf("%-10s %10s %10s %10s %10s %10s %10s\n", "resolution", "tolerance", "seconds", "cpu s", "sim_fit", "stage2 evals", "converged");
  // resolution x stage-II stopping tolerance (--stage2-tolerance): the reference point, resolution
  // 20 at 1e-6 (the Table 1 setting), comes last
  const std::vector<double> tolerances = a.stage2Tolerance > 0 ? std::vector<double>{a.stage2Tolerance}
                                                                : std::vector<double>{1e-4, 1e-5, 1e-6};
  for (int res : {5, 8, 12, 20}) {
    for (double tol : tolerances) {
      DesignBenchArgs b = a;
      b.resolution = res;
      b.accuracy = 0;
      b.stage2Tolerance = tol;
      json r = runOne(*m, a.data, b);
      json row = {{"resolution", res}, {"stage2_tolerance", tol}, {"seconds", r["total_seconds"]},
                  {"cpu_seconds", r["cpu_seconds"]}, {"load_average", r["load_average"]}, {"sim_fit", r["sim_fit"]},
                  {"stage2_evaluations", r["stage2"].value("iterations", 0)},
                  {"converged", r["stage2"].value("converged", false)}, {"sim_dofs", r["sim_dofs"]}};
      out["runs"].push_back(row);
      pts.push_back({(double)res, r.value("total_seconds", 0.0), r.value("sim_fit", 0.0), tol});
      std::printf("%-10d %10.0e %10.1f %10.1f %10.4f %10d %10s\n", res, tol, r.value("total_seconds", 0.0),
                  r.value("cpu_seconds", 0.0), r.value("sim_fit", 0.0), row["stage2_evaluations"].get<int>(),
                  row["converged"].get<bool>() ? "yes" : "no");
      std::fflush(stdout);
      if (!a.out.empty()) writeFileAtomically(a.out, out.dump(1) + "\n");
    }
  }
  // The automatic choice: --accuracy A picks the resolution from the graph's curvature (and the
  // stage-II tolerance: the automatic one unless --stage2-tolerance is given); compared with the
  // reference sweep point (resolution 20 at the tightest tolerance): sim_fit ratio and time ratio.
  const json& fine = out["runs"].back();
  out["accuracy_runs"] = json::array();
  std::printf("%-10s %10s %10s %10s %10s %10s\n", "accuracy", "resolution", "seconds", "sim_fit", "fit/fit20", "cpu/cpu20");
  for (double acc : {2 * kDefaultAccuracy, kDefaultAccuracy}) {
    DesignOptions o = optionsFor(*m, a.data, a);
    o.accuracy = acc;
    o.stage2Tolerance = a.stage2Tolerance;
    const double cpu0 = processCpuSeconds();
    DesignRun run = runDesign(o, nullptr);
    json r = designReportJson(run);
    const double cpu = processCpuSeconds() - cpu0;
    const double fitRatio = r.value("sim_fit", 0.0) / std::max(1e-300, fine.value("sim_fit", 0.0));
    // CPU time ratio: wall time on a shared machine varies with the load
    const double timeRatio = cpu / std::max(1e-300, fine.value("cpu_seconds", 0.0));
    json row = {{"accuracy", acc},
                {"resolution", r["resolution"]},
                {"predicted_error", r["resolution_choice"]["predicted_error"]},
                {"discretisation_error", r["discretisation_error"]},
                {"stage2_tolerance", run.design.parameters.value("stage2_tolerance", 0.0)},
                {"seconds", r["total_seconds"]},
                {"cpu_seconds", cpu},
                {"load_average", loadAverage()},
                {"sim_fit", r["sim_fit"]},
                {"sim_fit_ratio_to_resolution_20", fitRatio},
                {"cpu_time_ratio_to_resolution_20", timeRatio},
                {"converged", r["stage2"].value("converged", false)}};
    out["accuracy_runs"].push_back(row);
    std::printf("%-10.1e %10d %10.1f %10.4f %10.2f %10.2f\n", acc, r["resolution"].get<int>(),
                r.value("total_seconds", 0.0), r.value("sim_fit", 0.0), fitRatio, timeRatio);
    std::fflush(stdout);
    if (!a.out.empty()) writeFileAtomically(a.out, out.dump(1) + "\n");
  }
  if (!a.out.empty()) {
    // seconds (x, log) vs sim_fit (y) plot
    const int W = 640, H = 420, L = 70, B = 50;
    cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H);
    cairo_t* cr = cairo_create(s);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    double tmin = 1e300, tmax = 0, fmax = 0;
    for (auto& p : pts) { tmin = std::min(tmin, std::max(p[1], 1e-3)); tmax = std::max(tmax, p[1]); fmax = std::max(fmax, p[2]); }
    double lt0 = std::log10(tmin) - 0.2, lt1 = std::log10(std::max(tmax, tmin * 1.01)) + 0.2;
    auto X = [&](double t) { return L + (W - L - 20) * (std::log10(std::max(t, 1e-3)) - lt0) / (lt1 - lt0); };
    auto Y = [&](double f) { return H - B - (H - B - 30) * f / (fmax * 1.15 + 1e-12); };
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_move_to(cr, L, 20); cairo_line_to(cr, L, H - B); cairo_line_to(cr, W - 10, H - B);
    cairo_stroke(cr);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 12);
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s: sim_fit vs seconds (log), labels = resolution/stage-II tolerance", a.model.c_str());
    cairo_move_to(cr, L, 15); cairo_show_text(cr, buf);
    cairo_move_to(cr, W / 2 - 30, H - 12); cairo_show_text(cr, "seconds");
    cairo_move_to(cr, 5, H / 2); cairo_show_text(cr, "sim_fit");
    for (int k = 0; k <= 4; ++k) {
      double f = fmax * 1.15 * k / 4;
      std::snprintf(buf, sizeof buf, "%.4f", f);
      cairo_move_to(cr, 8, Y(f) + 4); cairo_show_text(cr, buf);
    }
    for (double t = std::pow(10.0, std::floor(lt0)); t <= std::pow(10.0, lt1); t *= 10) {
      if (X(t) < L) continue;
      std::snprintf(buf, sizeof buf, "%g", t);
      cairo_move_to(cr, X(t) - 8, H - B + 16); cairo_show_text(cr, buf);
    }
    cairo_set_source_rgb(cr, 0.1, 0.3, 0.8);
    cairo_set_line_width(cr, 2);
    for (double tol : tolerances) {  // one line per tolerance, through the resolutions
      bool first = true;
      for (auto& p : pts) {
        if (p[3] != tol) continue;
        if (first) cairo_move_to(cr, X(p[1]), Y(p[2]));
        else cairo_line_to(cr, X(p[1]), Y(p[2]));
        first = false;
      }
      cairo_stroke(cr);
    }
    for (auto& p : pts) {
      cairo_arc(cr, X(p[1]), Y(p[2]), 4, 0, 2 * M_PI);
      cairo_fill(cr);
      std::snprintf(buf, sizeof buf, "%d/%.0e", (int)p[0], p[3]);
      cairo_move_to(cr, X(p[1]) + 6, Y(p[2]) - 6); cairo_show_text(cr, buf);
    }
    std::string png = a.out + ".png";
    std::string tmp = temporaryPathFor(png);
    cairo_surface_write_to_png(s, tmp.c_str());
    cairo_destroy(cr);
    cairo_surface_destroy(s);
    commitTemporaryFile(tmp, png);
  }
  return 0;
}

}  // namespace weft::app
