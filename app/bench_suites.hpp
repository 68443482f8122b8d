// Benchmark suites of `weft bench` beyond `equilibrium` (app/bench_design.cpp).
#pragma once
#include <string>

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
  std::string solver = "auto";  // design: stage-I factorisation (auto, cholmod, ldlt)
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
};

// Per model: report.json's fields beside the paper's figures (paper_seconds, paper_sim_fit).
int runDesignBench(const DesignBenchArgs& args);
// Resolution x solver tolerance sweep on one model: seconds vs sim_fit, JSON + PNG plot.
int runTradeoffBench(const DesignBenchArgs& args);

}  // namespace weft::app
