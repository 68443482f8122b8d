// `weft bench <suite>`: reproducible benchmarks on the reference models, written as JSON plus a
// printed table. Suites are dispatched by name from the table in addBenchCommand; add a suite by
// writing a `int runX(const DesignBenchArgs&)` (or BenchOptions) and one line in kSuites. Every
// suite's JSON starts as a copy of `record` (the common head: commit, date, machine, parameters;
// app/bench_record.cpp), filled in by the dispatcher before the suite runs.
//   equilibrium: Newton equilibrium of each model from the straight-ribbon state (paper widths and
//     thicknesses from models.json, E = 2000, nu = 0.3, attraction weight 100 with the crossings'
//     share 0.01 and closest points held fixed, gradient tolerance 1e-8), as in the authors'
//     pipeline (reference-notes §4.2, §5).

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "bench_suites.hpp"
#include "commands.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/timing.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

namespace weft::app {

namespace {

// The design and tradeoff suites' fields (data, models, resolution, threads, out, solver, stages,
// ...) live in DesignBenchArgs so those suites get them without a copy; the rest is equilibrium's.
struct BenchOptions : DesignBenchArgs {
  std::string suite;
  int maxIterations = 400;  // bob_quad_1 (329) and the Klein bottle (305) need more than the authors' 200
  std::string ordering = "default";
  double shiftDecrease = 2;
  int factorThreads = 1;
  double skipUnshiftedAbove = -1;  // < 0: the solver's default
  int probeEvery = -1;  // < 0: the solver's default
};

// The authors' released code on this machine (issue 3: equilibrium from the straight state at
// resolution 20, 2 threads, wall seconds, medians of 4; the Klein bottle stops at 200 iterations
// without converging). 0 = not measured.
double authorsEquilibriumSeconds(const std::string& name) {
  static const std::map<std::string, double> kSeconds{{"sphere_1", 1.55},
                                                      {"simple_hemoglobin_5_1", 2.01},
                                                      {"small_pseudo_sphere_1", 6.10},
                                                      {"regular_torus_1", 8.27},
                                                      {"kleinbottle_projected_1", 83.0}};
  auto it = kSeconds.find(name);
  return it == kSeconds.end() ? 0.0 : it->second;
}

int runEquilibrium(const BenchOptions& o) {
  if (o.resolution < 5) throw InputError("--resolution: must be at least 5 edges per segment");
  sim::LinearSolverKind kind = sim::LinearSolverKind::Auto;
  if (o.solver == "cholmod") kind = sim::LinearSolverKind::Cholmod;
  else if (o.solver == "ldlt") kind = sim::LinearSolverKind::SimplicialLDLT;
  else if (o.solver == "cholmod-simplicial") kind = sim::LinearSolverKind::CholmodSimplicial;
  else if (o.solver == "supernodal") kind = sim::LinearSolverKind::Supernodal;
  else if (o.solver != "auto") throw InputError("--solver: expected auto, cholmod, cholmod-simplicial, ldlt or supernodal");
  sim::SparseOrdering ordering = sim::SparseOrdering::Default;
  if (o.ordering == "amd") ordering = sim::SparseOrdering::Amd;
  else if (o.ordering == "metis") ordering = sim::SparseOrdering::Metis;
  else if (o.ordering == "nesdis") ordering = sim::SparseOrdering::Nesdis;
  else if (o.ordering != "default") throw InputError("--ordering: expected default, amd, metis or nesdis");

  const std::vector<BenchModel> entries = selectModels(readModelsJson(o.data), o.data, o.models);
  nlohmann::json out = o.record;
  out["suite"] = "equilibrium";
  out["resolution"] = o.resolution;
  out["threads"] = o.threads;
  out["settings"] = {{"young_modulus", 2000}, {"poisson", 0.3}, {"attraction_weight", 100},
                     {"joint_weight", 0.01}, {"closest_points", "fixed"}, {"gradient_tolerance", 1e-8},
                     {"max_iterations", o.maxIterations}};
  out["models"] = nlohmann::json::array();
  std::printf("%-26s %8s %6s %9s %9s %9s %11s %13s %10s %5s %8s %9s %7s\n", "model", "sim_dofs", "iters", "seconds",
              "cpu_s", "setup_s", "fact(fail)", "energy", "|grad|", "conv", "rss_mb", "authors_s", "ratio");
  for (const BenchModel& entry : entries) {
    const std::string& name = entry.name;
    const auto dir = std::filesystem::path(o.data) / name;
    const auto t0 = std::chrono::steady_clock::now();
    const WeaveGraph graph = readGraphObj((dir / "graph.obj").string());
    const TriangleMesh surface = readSurfaceObj((dir / "surface.obj").string());
    const RibbonNetwork net = RibbonNetwork::build(graph, (dir / "graph.obj").string());
    sim::WeaveMaterial mat;
    mat.width = entry.width;
    mat.thickness = entry.thickness;
    sim::WeaveModel model(net, o.resolution, mat);
    model.setThreads(o.threads);
    if (entry.variableWidth) sim::applyDensityBasedWidths(model, entry.widthScale[0], entry.widthScale[1]);
    sim::AttractionSettings att;
    att.weight = 100;
    att.jointWeight = 0.01;
    att.holdClosestPointsFixed = true;
    if (entry.hasFeatures) {
      att.jointWeight = entry.featureJointWeight;
      att.featureMultiplier = entry.featureMultiplier;
      att.featureCrossings = entry.featureCrossings;
    }
    model.setTarget(std::make_shared<SurfaceQuery>(surface), att);
    sim::EquilibriumOptions eo;
    eo.gradientTolerance = 1e-8;
    eo.maxIterations = o.maxIterations;
    eo.solver = kind;
    eo.ordering = ordering;
    eo.shiftDecrease = o.shiftDecrease;
    eo.factorizationThreads = o.factorThreads;
    if (o.skipUnshiftedAbove >= 0) eo.skipUnshiftedAbove = o.skipUnshiftedAbove;
    if (o.probeEvery >= 0) eo.probeUnshiftedEvery = o.probeEvery;
    if (entry.fixBoundary)
      for (int c = 0; c < model.numCrossings(); ++c)
        if (net.crossings()[c].valence < 4)
          for (int d = 0; d < 3; ++d) eo.fixedVariables.push_back(model.crossingDofOffset(c) + d);
    const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu0 = processCpuSeconds();
    const sim::EquilibriumResult r = sim::solveEquilibrium(model, eo);
    const double cpu = processCpuSeconds() - cpu0;
    nlohmann::json row;
    row["name"] = name;
    row["sim_dofs"] = model.numSimDofs();
    row["newton_iterations"] = r.iterations;
    row["seconds"] = r.seconds;
    row["setup_seconds"] = setup;
    row["cpu_seconds"] = cpu;  // process CPU time of the solve (all threads; robust to machine load)
    row["assembly_seconds"] = r.assemblySeconds;
    row["factor_seconds"] = r.factorSeconds;
    row["solve_seconds"] = r.solveSeconds;
    row["line_search_seconds"] = r.lineSearchSeconds;
    row["frame_update_seconds"] = r.frameSeconds;
    row["norm_estimate_seconds"] = r.normSeconds;
    row["factorizations"] = r.factorizations;
    row["factor_nonzeros"] = r.factorNonZeros;
    row["failed_factorizations"] = r.failedFactorizations;
    row["energy_evaluations"] = r.energyEvaluations;
    row["energy"] = r.energy;
    row["gradient_norm"] = r.gradientNorm;
    row["converged"] = r.converged;
    row["status"] = r.status;
    row["solver"] = r.solver;
    row["peak_rss_mb"] = peakRssMb();
    const double authors = o.resolution == 20 ? authorsEquilibriumSeconds(name) : 0.0;
    if (authors > 0) {
      // the authors' wall seconds over ours (the resolution-20 reference figures only)
      row["authors_seconds"] = authors;
      row["speedup_vs_authors"] = authors / std::max(1e-9, r.seconds);
    }
    nlohmann::json hist = nlohmann::json::array();
    for (const auto& h : r.history)
      hist.push_back({{"iteration", h.iteration}, {"energy", h.energy}, {"gradient_norm", h.gradientNorm},
                      {"step", h.stepLength}, {"seconds", h.seconds}, {"shift", h.shift},
                      {"factorizations", h.factorizations}, {"energy_evaluations", h.energyEvaluations}});
    row["history"] = hist;
    out["models"].push_back(row);
    char fact[32], ref[32] = "-", ratio[32] = "-";
    std::snprintf(fact, sizeof fact, "%d(%d)", r.factorizations, r.failedFactorizations);
    if (authors > 0) {
      std::snprintf(ref, sizeof ref, "%.2f", authors);
      std::snprintf(ratio, sizeof ratio, "%.2f", authors / std::max(1e-9, r.seconds));
    }
    std::printf("%-26s %8d %6d %9.3f %9.3f %9.3f %11s %13.6e %10.2e %5s %8.0f %9s %7s\n", name.c_str(),
                model.numSimDofs(), r.iterations, r.seconds, cpu, setup, fact, r.energy, r.gradientNorm,
                r.converged ? "yes" : "no", peakRssMb(), ref, ratio);
    std::fflush(stdout);
  }
  if (!o.out.empty()) writeFileAtomically(o.out, out.dump(1) + "\n");
  return 0;
}

// The command line's values, for the record head.
nlohmann::json parametersJson(const BenchOptions& o) {
  return {{"data", o.data},
          {"models", o.models},
          {"model", o.model},
          {"resolution", o.resolution},
          {"threads", o.threads},
          {"max_iterations", o.maxIterations},
          {"solver", o.solver},
          {"ordering", o.ordering},
          {"factor_threads", o.factorThreads},
          {"shift_decrease", o.shiftDecrease},
          {"skip_unshifted_above", o.skipUnshiftedAbove},
          {"probe_unshifted_every", o.probeEvery},
          {"stages", o.stages},
          {"accuracy", o.accuracy},
          {"optimizer", o.optimizer},
          {"time_budget", o.timeBudget},
          {"stage2_tolerance", o.stage2Tolerance},
          {"stage3_method", o.stage3Method},
          {"single_order", o.singleOrder},
          {"stage3_margin", o.stage3Margin},
          {"stage3_optimizer", o.stage3Optimizer},
          {"refine_rounds", o.refineRounds},
          {"refine_exponent", o.refineExponent},
          {"stage1_rest_length_weight", o.stage1RestLengthWeight},
          {"stage1_smoothing_weight", o.stage1SmoothingWeight},
          {"checkpoint_dir", o.checkpointDir},
          {"graph_methods", o.graphMethods},
          {"graph_design", o.graphDesign}};
}

}  // namespace

void addBenchCommand(CLI::App& app, CommandRunner& run) {
  // The suites: name -> runner. Add new suites (design, tradeoff, ...) here.
  static const std::map<std::string, std::function<int(const BenchOptions&)>> kSuites{
      {"equilibrium", runEquilibrium},
      {"design", [](const BenchOptions& o) { return runDesignBench(o); }},
      {"tradeoff", [](const BenchOptions& o) { return runTradeoffBench(o); }},
      {"graph", [](const BenchOptions& o) { return runGraphBench(o); }}};
  auto opts = std::make_shared<BenchOptions>();
  auto* sub = app.add_subcommand("bench", "Benchmarks on the reference models (suites: equilibrium, design, tradeoff, graph)");
  std::string names;
  for (const auto& [k, v] : kSuites) names += (names.empty() ? "" : ", ") + k;
  sub->add_option("suite", opts->suite, "Benchmark suite: " + names)->required();
  sub->add_option("--data", opts->data, "Folder with models.json and <model>/{graph,surface}.obj")->required();
  sub->add_option("--models", opts->models, "Comma-separated model names (default: all)");
  sub->add_option("--resolution", opts->resolution, "Rod edges per segment (>= 5)")->capture_default_str();
  sub->add_option("--threads", opts->threads, "Worker threads (0 = all cores)")->capture_default_str();
  sub->add_option("--max-iterations", opts->maxIterations, "Newton iteration limit")->capture_default_str();
  sub->add_option("--solver", opts->solver, "Sparse solver: auto, cholmod, cholmod-simplicial, ldlt, supernodal (design: the stage-I factorisation)")->capture_default_str();
  sub->add_option("--factor-threads", opts->factorThreads,
                  "equilibrium: threads of the LDL^T factorisation (same factor for any count)")
      ->capture_default_str();
  sub->add_option("--shift-decrease", opts->shiftDecrease, "equilibrium: tau divisor after a shifted Newton step")->capture_default_str();
  sub->add_option("--skip-unshifted-above", opts->skipUnshiftedAbove,
                  "equilibrium: after a shifted step, start at the decayed shift while it is above this (default: solver's)");
  sub->add_option("--probe-unshifted-every", opts->probeEvery,
                  "equilibrium: in a run of shifted Newton steps, try the unshifted Hessian every k-th (1 = always; default: solver's)");
  sub->add_option("--ordering", opts->ordering, "Fill-reducing ordering: default, amd, metis, nesdis")->capture_default_str();
  sub->add_option("--out", opts->out, "Write results as JSON here");
  sub->add_option("--model", opts->model, "tradeoff: the model to sweep");
  sub->add_option("--stages", opts->stages, "design, tradeoff: stages to run (comma list of 1,2,3,flip; all; or paper = 1,2 where models.json says two_stages_only, else all)")->capture_default_str();
  sub->add_option("--accuracy", opts->accuracy, "design: choose each model's resolution from this accuracy (as weft design --accuracy) instead of --resolution");
  sub->add_option("--optimizer", opts->optimizer, "design, tradeoff: stage-II optimiser, lbfgs or gauss-newton")
      ->capture_default_str();
  sub->add_option("--time-budget", opts->timeBudget, "design, tradeoff: stage-II time budget per model (s, 0 = none)");
  sub->add_option("--stage2-tolerance", opts->stage2Tolerance,
                  "design, tradeoff: stage-II relative stopping tolerance (0 = automatic, as weft design; tradeoff: sweep 1e-4, 1e-5, 1e-6)");
  sub->add_option("--stage3-method", opts->stage3Method, "design: stage-III method (as weft design --stage3-method)");
  sub->add_flag("--single-order", opts->singleOrder, "design: stage III then flipping only (as weft design --single-order)");
  sub->add_option("--stage3-margin", opts->stage3Margin, "design: as weft design --stage3-margin");
  sub->add_option("--refine-rounds", opts->refineRounds, "design, tradeoff: fit-refinement rounds (as weft design --refine-rounds; 0 = off; tradeoff: 0 unless given)");
  sub->add_option("--refine-exponent", opts->refineExponent, "design: as weft design --refine-exponent");
  sub->add_option("--stage3-optimizer", opts->stage3Optimizer, "design: stage-III optimiser (as weft design --stage3-optimizer)");
  sub->add_option("--stage1-rest-length-weight", opts->stage1RestLengthWeight,
                  "design: stage-I rest-length regularisation weight (as weft design; default 0.001)");
  sub->add_option("--stage1-smoothing-weight", opts->stage1SmoothingWeight,
                  "design: stage-I curvature smoothing weight (as weft design; default 0.01)");
  sub->add_option("--graph-methods", opts->graphMethods,
                  "graph: automatic graph methods to compare with the designer graph (comma list of isotropic, field)")
      ->capture_default_str();
  sub->add_flag("--design", opts->graphDesign, "graph: also run weft design (default settings) on every graph");
  sub->add_option("--checkpoint-dir", opts->checkpointDir,
                  "design: checkpoint each model to DIR/<model>/checkpoint.json and resume from it when present "
                  "(total and CPU seconds then cover the resumed part; the stage cells keep the checkpointed ones)");
  sub->callback([opts, &run] {
    run = [opts] {
      const auto it = kSuites.find(opts->suite);
      if (it == kSuites.end()) throw InputError("bench: unknown suite \"" + opts->suite + "\"");
      std::unique_ptr<tbb::global_control> limit;
      if (opts->threads > 0)
        limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      size_t(opts->threads));
      BenchOptions o = *opts;
      o.record = benchRecordHead(o.suite, parametersJson(o));
      return it->second(o);
    };
  });
}

}  // namespace weft::app
