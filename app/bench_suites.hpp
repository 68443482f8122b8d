// Benchmark suites of `weft bench` beyond `equilibrium` (app/bench_design.cpp). DesignBenchArgs is
// also the base of cmd_bench.cpp's BenchOptions, so every flag binds to one field. Every suite's
// JSON output starts with the common record head (args.record, benchRecordHead below).
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace weft::app {

struct DesignBenchArgs {
  std::string data;    // folder with models.json
  std::string models;  // comma-separated; empty = all
  std::string model;   // tradeoff: the one model
  int resolution = 20;
  int threads = 0;
  std::string out;     // JSON path (tradeoff also writes OUT.png)
  std::string stages = "1,2";
  double timeBudget = 0;
  double accuracy = 0;  // design: > 0 = resolution chosen per model (weft design --accuracy)
  std::string solver = "auto";  // equilibrium: the Newton factorisation; design: stage I's (weft bench --solver)
  std::string optimizer = "gauss-newton";  // stage-II optimiser (weft design --optimizer)
  std::string stage3Method;     // empty = the pipeline's default (weft design --stage3-method)
  bool singleOrder = false;     // weft design --single-order
  double stage3Margin = -1;     // < 0 = the pipeline's default (weft design --stage3-margin)
  std::string stage3Optimizer;  // empty = the pipeline's default (weft design --stage3-optimizer)
  // design: when set, each model checkpoints to DIR/<model>/checkpoint.json and a run resumes from
  // it (skipping the stages it finished), as weft design --resume does
  std::string checkpointDir;
  double stage1RestLengthWeight = -1;  // < 0 = the pipeline's default (weft design's)
  double stage1SmoothingWeight = -1;
  double stage2Tolerance = 0;  // 0 = the pipeline's automatic choice (weft design --stage2-tolerance)
  int refineRounds = -1;       // < 0 = the pipeline's default (weft design --refine-rounds)
  double refineExponent = -1;  // < 0 = the pipeline's default (weft design --refine-exponent)
  // graph: the automatic graph methods compared with the designer graph, and whether `weft
  // design` (defaults) runs on every graph
  std::string graphMethods = "isotropic,field";
  bool graphDesign = false;
  // The record head (benchRecordHead), set by `weft bench` before the suite runs: a suite's JSON
  // output starts as a copy of it and adds its results.
  nlohmann::json record = nlohmann::json::object();
};

// One models.json entry, checked (app/bench_common.cpp): the paper's parameters of a model.
struct BenchModel {
  std::string name;
  double width = 0, thickness = 0;      // ribbon_width, ribbon_thickness (model units, > 0)
  bool variableWidth = false;           // variable_width with width_scale_range [lo, hi]
  double widthScale[2] = {1, 1};
  bool fixBoundary = false;             // fix_boundary
  bool twoStagesOnly = false;           // two_stages_only (Table 1: stages I and II only)
  // feature_weights "a, m, i1, i2, ..." (crossing share, feature multiplier, feature crossings);
  // "-1" = none (hasFeatures false)
  bool hasFeatures = false;
  double featureJointWeight = 0.01, featureMultiplier = 1;
  std::vector<int> featureCrossings;
  double paperSimFit = 0;               // paper_sim_fit (0 = absent)
  nlohmann::json paperSeconds = nlohmann::json::object();  // paper_seconds {stage1, stage2, stage3, total}
};

// DATA/models.json: an object with a "models" array (InputError naming the file otherwise).
nlohmann::json readModelsJson(const std::string& dataDir);
// The entries named in the comma list `names`, in that order (all of models.json when empty);
// an unknown name or an entry with missing or invalid fields is an InputError naming models.json.
std::vector<BenchModel> selectModels(const nlohmann::json& models, const std::string& dataDir, const std::string& names);
std::vector<std::string> splitList(const std::string& commaList);  // trimmed, empty items dropped
double peakRssMb();    // this process's peak resident set (MB)
double loadAverage();  // 1-minute load average (-1 when unavailable)

// The head of every suite's JSON record (app/bench_record.cpp): "schema" ("weft.bench/1"),
// "suite", "commit" (git describe of the source tree at build time, "unknown" outside a
// checkout), "date" (UTC, ISO 8601), "machine" {cores, cpu_model, load_average [1, 5, 15 min],
// system} and "parameters" (the command line's values). Kept records live in docs/benchmarks/;
// docs/benchmarks/make_summary.py turns them into docs/benchmarks.md.
nlohmann::json benchRecordHead(const std::string& suite, const nlohmann::json& parameters);
// This machine as in the record head (cores, CPU model, load average now, system).
nlohmann::json benchMachine();

// Per model: report.json's fields beside the paper's figures (paper_seconds, paper_sim_fit).
int runDesignBench(const DesignBenchArgs& args);
// Resolution x solver tolerance sweep on one model: seconds vs sim_fit, JSON + PNG plot.
int runTradeoffBench(const DesignBenchArgs& args);
// Designer graph vs automatic graphs at the designer's crossing count (app/bench_graph.cpp).
int runGraphBench(const DesignBenchArgs& args);

}  // namespace weft::app
