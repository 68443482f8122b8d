// The design pipeline end to end on a small woven cap: stages run, design.json reloads to the same
// equilibrium, checkpoints resume without redoing finished stages, and --init warm-starts.
#include <catch2/catch.hpp>
#include <filesystem>

#include "cap_scene.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"

using namespace weft;
namespace fs = std::filesystem;

namespace {
DesignOptions capOptions(const fs::path& dir) {
  weft::test::writeCapInputs(dir);
  DesignOptions o;
  o.targetPath = (dir / "target.obj").string();
  o.graphPath = (dir / "graph.obj").string();
  o.resolution = 6;
  o.stage2MaxIterationsPerPhase = 8;
  o.refineRounds = 0;  // the stages' own checkpoints and reports; the refinement: its own test below
  return o;
}

// A cap state that separates in stage III. The cap itself does not separate after stage II; a
// ribbon whose rest lengths are 4% short pulls away where it passes under others. Runs stages I
// and II into o.checkpointPath, then tries the ribbons in turn: each edit is saved as the
// checkpoint and `o` (its own stages, resumed) runs on it until stage III finds separation.
struct SeparatingCap {
  Design shortened;  // the edited stage-II design (also the checkpoint's content when found)
  DesignRun run;     // the run on it that separated
  bool found = false;
};
SeparatingCap separatingCap(DesignOptions& o) {
  const auto laterStages = o.stages;
  o.stages = {"1", "2"};
  o.resume = false;
  runDesign(o, nullptr);
  const Design cp2 = loadDesign(o.checkpointPath);
  REQUIRE(cp2.stage == "stage2");
  size_t S = 0;
  for (auto& r : cp2.ribbons) S += r.segments.size();
  o.stages = laterStages;
  o.resume = true;
  SeparatingCap out;
  for (size_t rb = 0; rb < cp2.ribbons.size() && !out.found; ++rb) {
    out.shortened = cp2;
    for (int sgi : out.shortened.ribbons[rb].segments) out.shortened.p[(o.resolution - 1) * S + sgi] *= 0.96;
    saveDesign(out.shortened, o.checkpointPath);
    out.run = runDesign(o, nullptr);
    out.found = out.run.stage3.ran && !out.run.stage3Separation.skipped;
  }
  return out;
}
}  // namespace

TEST_CASE("design: the fit refinement runs last, never raises sim_fit, checkpoints and resumes") {
  auto dir = weft::test::tempDir("refine");
  DesignOptions o = capOptions(dir);
  o.stages = {"1", "2"};
  o.refineRounds = 2;
  o.refineEvaluations = 8;
  o.checkpointPath = (dir / "checkpoint.json").string();
  DesignRun run = runDesign(o, nullptr);
  REQUIRE(run.refine.ran);
  INFO(run.refine.status);
  CHECK(run.refine.converged);
  CHECK(run.design.stage == "refine");
  CHECK(run.refine.simFit <= run.stage2.simFit);
  CHECK(run.design.metrics["sim_fit"] == Approx(run.refine.simFit).epsilon(1e-9));
  CHECK(run.refine.cpuSeconds > 0);
  int rows = 0;
  for (auto& r : run.convergence) rows += r.stage == "refine";
  CHECK(rows == run.refine.iterations);
  CHECK(rows > 0);
  auto rep = designReportJson(run);
  CHECK(rep["refine"]["ran"].get<bool>());
  CHECK(rep["last_stage"] == "refine");
  REQUIRE(fs::exists(o.checkpointPath));
  CHECK(loadDesign(o.checkpointPath).stage == "refine");
  writeDesignOutputs(run, (dir / "out").string());
  ReloadCheck rc = checkDesignReload(loadDesign((dir / "out" / "design.json").string()));
  CHECK(rc.converged);
  CHECK(rc.maxPointDeviation < 1e-5);
  // a resume re-runs nothing: the reports come from the checkpoint, the design is the same
  o.resume = true;
  DesignRun again = runDesign(o, nullptr);
  CHECK(again.refine.ran);
  CHECK(again.refine.iterations == run.refine.iterations);
  for (auto& r : again.convergence) CHECK(r.stage != "refine");
  CHECK(again.design.metrics["sim_fit"] == Approx(run.design.metrics["sim_fit"]).epsilon(1e-9));
  // off: no refinement, the stage-II design is the result
  DesignOptions off = capOptions(weft::test::tempDir("refine-off"));
  off.stages = {"1", "2"};
  DesignRun plain = runDesign(off, nullptr);
  CHECK(!plain.refine.ran);
  CHECK(plain.design.stage == "stage2");
}

TEST_CASE("design: stages I and II on a small cap, reload reproduces the equilibrium") {
  auto dir = weft::test::tempDir("pipeline");
  DesignOptions o = capOptions(dir);
  o.stages = {"1", "2"};
  DesignRun run = runDesign(o, nullptr);
  CHECK(run.stage1.ran);
  CHECK(run.stage2.ran);
  CHECK(run.stage1.converged);
  CHECK(run.design.stage == "stage2");
  CHECK(std::isfinite(run.design.metrics["sim_fit"]));
  CHECK(run.design.metrics["sim_fit"] > 0);
  CHECK(!run.convergence.empty());
  for (auto& r : run.convergence) CHECK(std::isfinite(r.objective));
  // CPU seconds per stage: measured (the stages do work), within the run's total
  CHECK(run.stage1.cpuSeconds > 0);
  CHECK(run.stage2.cpuSeconds > 0);
  CHECK(run.stage3.cpuSeconds == 0);  // did not run
  CHECK(run.stage1.cpuSeconds + run.stage2.cpuSeconds <= run.totalCpuSeconds + 1e-6);
  auto rep = designReportJson(run);
  CHECK(rep["stage2"]["cpu_seconds"].get<double>() == run.stage2.cpuSeconds);
  CHECK(rep["cpu_seconds"].get<double>() == run.totalCpuSeconds);
  writeDesignOutputs(run, (dir / "out").string());
  Design d = loadDesign((dir / "out" / "design.json").string());
  ReloadCheck rc = checkDesignReload(d);
  CHECK(rc.converged);
  CHECK(rc.newtonIterations <= 3);
  CHECK(rc.gradientNorm < 1e-7);
  CHECK(rc.maxPointDeviation < 1e-5);
  // every ribbon's rest shape is consistent with the model (positive lengths, finite angles)
  for (auto& r : d.ribbons) {
    for (double l : r.restLengths) CHECK(l > 0);
    for (double a : r.turningAngles) CHECK(std::abs(a) < M_PI);
  }
}

TEST_CASE("design: checkpoint after stage I, resume skips it; --init warm start") {
  auto dir = weft::test::tempDir("resume");
  DesignOptions o = capOptions(dir);
  o.stages = {"1"};
  o.checkpointPath = (dir / "checkpoint.json").string();
  DesignRun first = runDesign(o, nullptr);
  REQUIRE(fs::exists(o.checkpointPath));
  Design cp = loadDesign(o.checkpointPath);
  CHECK(cp.stage == "stage1");
  // resume with stages 1,2: stage I is not run again (its report comes from the checkpoint)
  o.stages = {"1", "2"};
  o.resume = true;
  DesignRun second = runDesign(o, nullptr);
  CHECK(second.stage1.ran);
  CHECK(second.stage1.seconds == Approx(first.stage1.seconds));
  CHECK(second.stage1.iterations == first.stage1.iterations);
  CHECK(second.stage2.ran);
  // --init from the stage-I design: stage II starts from it, better than from the raw initial design
  DesignOptions w = capOptions(dir);
  w.stages = {"2"};
  w.stage2MaxIterationsPerPhase = 1;  // one evaluation per phase: the design stays near its start
  DesignRun cold = runDesign(w, nullptr);
  w.initDesign = o.checkpointPath;  // now the stage-II checkpoint of the resumed run
  const Design init = loadDesign(o.checkpointPath);
  DesignRun warm = runDesign(w, nullptr);
  CHECK(!warm.stage1.ran);
  auto dist = [&](const std::vector<double>& a) {
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += (a[i] - init.p[i]) * (a[i] - init.p[i]);
    return std::sqrt(s);
  };
  REQUIRE(warm.design.p.size() == init.p.size());
  CHECK(dist(warm.design.p) < 0.1 * dist(cold.design.p));
  // a design of another graph is refused with a clear error (another resolution of the same graph
  // is transferred: test_design_transfer.cpp)
  auto other = weft::test::tempDir("resume-other");
  DesignOptions bad = capOptions(other);
  WeaveGraph g4 = weft::test::planarGridGraph(4, 0.3);
  for (auto& p : g4.nodes) p = Eigen::Vector3d(p.x() - 0.45, p.y() - 0.45, 1.0).normalized();
  validateAndMergeGraph(g4, "cap4");
  writeGraphObj(g4, (other / "graph.obj").string());
  bad.stages = {"1"};
  bad.initDesign = o.checkpointPath;
  CHECK_THROWS_AS(runDesign(bad, nullptr), InputError);
}

TEST_CASE("design: crossing forces are reported and kept flips are recorded in the design") {
  auto dir = weft::test::tempDir("flip");
  DesignOptions o = capOptions(dir);
  o.stages = {"1", "flip"};
  DesignRun run = runDesign(o, nullptr);
  REQUIRE(run.flip.ran);
  CHECK(run.forcesComputed);
  CHECK(!run.flip.status.empty());
  double total = 0;
  int separating = 0;
  for (auto& c : run.design.crossings) {
    CHECK(std::isfinite(c.separationForce));
    if (c.separationForce > 0) { total += c.separationForce; ++separating; }
  }
  // the flip stage's objective is the total separation it ended with
  CHECK(total == Approx(run.flip.objective).margin(1e-12));
  // kept flips changed over/under in the saved design (relative to the BFS alternation)
  WeaveGraph g = readGraphObj(o.graphPath);
  RibbonNetwork fresh = RibbonNetwork::build(g);
  for (int c : run.flippedCrossings)
    CHECK(run.design.crossings[c].type != static_cast<int>(fresh.crossings()[c].type));
  int changed = 0;
  for (size_t c = 0; c < fresh.crossings().size(); ++c)
    changed += run.design.crossings[c].type != static_cast<int>(fresh.crossings()[c].type);
  CHECK(changed == (int)run.flippedCrossings.size());
  auto rep = designReportJson(run);
  CHECK(rep["separating_crossings"] == separating);
  CHECK(rep["flip"]["ran"] == true);
  CHECK(rep["separating_crossings_before_flip"].get<int>() >= 0);
}

namespace {
// Cancels the run at the first progress report of the given phase.
struct CancelAt : Progress {
  std::string phase;
  explicit CancelAt(std::string p) : phase(std::move(p)) {}
  void report(const std::string& ph, double, const std::string&) override {
    if (ph == phase) cancel();
  }
};
}  // namespace

TEST_CASE("design: stage III after stage II reports separation, checkpoints, resumes and cancels") {
  auto dir = weft::test::tempDir("stage3");
  DesignOptions o = capOptions(dir);
  o.checkpointPath = (dir / "checkpoint.json").string();
  o.stages = {"1", "2", "3"};
  o.stage3MaxIterations = 15;
  const SeparatingCap cap = separatingCap(o);
  REQUIRE(cap.found);
  const Design& shortened = cap.shortened;
  const DesignRun& run = cap.run;
  CHECK(run.design.stage == "stage3");
  auto rep = designReportJson(run);
  const auto& s3 = rep["stage3"];
  INFO(s3.dump());
  for (const char* k : {"seconds", "iterations", "status", "converged", "separating_crossings_before",
                        "separating_crossings_after", "max_separation_force_before", "max_separation_force_after"})
    CHECK(s3.contains(k));
  CHECK(s3["separating_crossings_before"].get<int>() > 0);
  CHECK(s3["separating_crossings_after"].get<int>() < s3["separating_crossings_before"].get<int>());
  CHECK(s3["total_separation_force_after"].get<double>() < s3["total_separation_force_before"].get<double>());
  // stage III is the last stage: the report's separation is its "after"
  CHECK(rep["separating_crossings"] == s3["separating_crossings_after"]);
  CHECK(rep["max_separation_force"].get<double>() == Approx(s3["max_separation_force_after"].get<double>()).margin(1e-15));
  int rows3 = 0;
  for (auto& r : run.convergence)
    if (r.stage == "3") {
      // the first evaluation violates a constraint: its augmented-Lagrangian term is positive;
      // later ones may be feasible with zero multipliers (term 0); the polish has no contact term
      if (rows3 == 0) CHECK(r.contact > 0);
      ++rows3;
      CHECK(r.separating >= 0);
      if (r.phase == "polish") CHECK(r.contact == 0);
      else CHECK(r.contact >= 0);
    }
  CHECK(rows3 >= 1);  // one row per successful evaluation (rejected ones have none)
  CHECK(rows3 <= s3["iterations"].get<int>());
  writeDesignOutputs(run, (dir / "out").string());
  Design d = loadDesign((dir / "out" / "design.json").string());
  ReloadCheck rc = checkDesignReload(d);
  CHECK(rc.converged);
  CHECK(rc.maxPointDeviation < 1e-5);
  // resume: nothing is re-run, the stage-III report comes from the checkpoint
  const Design edited = loadDesign(o.checkpointPath);
  REQUIRE(edited.stage == "stage3");
  DesignRun again = runDesign(o, nullptr);
  CHECK(again.stage3.seconds == Approx(run.stage3.seconds));
  CHECK(again.stage3Separation.separatingAfter == run.stage3Separation.separatingAfter);
  CHECK(again.convergence.empty());
  // cancellation inside stage III: Cancelled, and the checkpoint keeps the last finished stage
  saveDesign(shortened, o.checkpointPath);
  CancelAt cancelInStage3("stage 3");
  CHECK_THROWS_AS(runDesign(o, &cancelInStage3), Cancelled);
  CHECK(loadDesign(o.checkpointPath).stage == "stage2");
}

TEST_CASE("design: both stage orders from one stage-II state, the lower sim_fit kept") {
  auto dir = weft::test::tempDir("orders");
  DesignOptions o = capOptions(dir);
  o.checkpointPath = (dir / "checkpoint.json").string();
  o.stages = {"1", "2", "3", "flip"};
  o.stage3MaxIterations = 15;
  o.maxFlips = 3;
  o.bothOrders = false;
  const SeparatingCap cap = separatingCap(o);
  REQUIRE(cap.found);
  const Design& shortened = cap.shortened;
  const DesignRun& single = cap.run;
  saveDesign(shortened, o.checkpointPath);
  o.bothOrders = true;
  const DesignRun both = runDesign(o, nullptr);
  INFO(both.stage3.status);
  CHECK(both.stage3.status.find("stage order:") != std::string::npos);
  // the first order is the single-order run (deterministic), the second cost more time on top
  const bool keptFlipFirst = both.stage3.status.find("kept flipping first") != std::string::npos;
  CHECK(both.stage3.cpuSeconds > single.stage3.cpuSeconds);
  auto sepOf = [](const DesignRun& r) {
    int n = 0;
    for (auto& c : r.design.crossings) n += c.separationForce > 0;
    return n;
  };
  const double fitSingle = single.design.metrics.at("sim_fit"), fitBoth = both.design.metrics.at("sim_fit");
  CHECK(sepOf(both) <= sepOf(single));
  if (sepOf(both) == sepOf(single)) CHECK(fitBoth <= fitSingle + 1e-12);
  if (!keptFlipFirst) {
    CHECK(fitBoth == Approx(fitSingle).epsilon(1e-9));
    CHECK(both.flippedCrossings == single.flippedCrossings);
  }
  // over/under in the saved design is the kept order's, and the design reloads to its equilibrium
  WeaveGraph g = readGraphObj(o.graphPath);
  RibbonNetwork fresh = RibbonNetwork::build(g);
  int changed = 0;
  for (size_t c = 0; c < fresh.crossings().size(); ++c)
    changed += both.design.crossings[c].type != static_cast<int>(fresh.crossings()[c].type);
  CHECK(changed == (int)both.flippedCrossings.size());
  writeDesignOutputs(both, (dir / "out").string());
  ReloadCheck rc = checkDesignReload(loadDesign((dir / "out" / "design.json").string()));
  CHECK(rc.converged);
  CHECK(rc.maxPointDeviation < 1e-5);
  // the checkpoint holds the kept design with every stage done: a resume re-runs nothing
  DesignRun again = runDesign(o, nullptr);
  CHECK(again.convergence.empty());
  CHECK(double(again.design.metrics["sim_fit"]) == Approx(fitBoth).epsilon(1e-6));
}

namespace {
// Cancels at the first stage-II progress report of the given phase ("phase 2 evaluation ...").
struct CancelInPhase : Progress {
  std::string prefix;
  explicit CancelInPhase(int phase) : prefix("phase " + std::to_string(phase) + " ") {}
  void report(const std::string& ph, double, const std::string& message) override {
    if (ph == "stage 2" && message.rfind(prefix, 0) == 0) cancel();
  }
};
}  // namespace

TEST_CASE("design: a checkpoint inside stage II after each phase; resume continues with the next phase") {
  auto dir = weft::test::tempDir("stage2_phases");
  DesignOptions o = capOptions(dir);
  o.stages = {"1", "2"};
  o.checkpointPath = (dir / "whole.json").string();
  const DesignRun whole = runDesign(o, nullptr);
  REQUIRE(whole.stage2.ran);
  {
    const Design done = loadDesign(o.checkpointPath);
    CHECK(done.stage == "stage2");
    CHECK_FALSE(done.parameters.contains("stage2_progress"));  // a finished stage II leaves none
  }
  // interrupted in phase 2: the checkpoint holds phase 1's result, labelled with stage I
  o.checkpointPath = (dir / "cut.json").string();
  CancelInPhase cancelInPhase2(2);
  CHECK_THROWS_AS(runDesign(o, &cancelInPhase2), Cancelled);
  const Design cut = loadDesign(o.checkpointPath);
  CHECK(cut.stage == "stage1");
  REQUIRE(cut.parameters.contains("stage2_progress"));
  CHECK(cut.parameters["stage2_progress"]["phases_done"] == 1);
  CHECK(cut.parameters["stage2_progress"]["target_weight"].get<double>() > 0);
  // resume: stage I is not re-run, stage II continues at phase 2 from the same state with the same
  // normalisations and levelled weight, so it takes the whole run's iterates
  o.resume = true;
  const DesignRun resumed = runDesign(o, nullptr);
  CHECK(resumed.stage2.ran);
  CHECK(resumed.stage1.ran);  // its report comes from the checkpoint
  CHECK(resumed.stage1.iterations == whole.stage1.iterations);
  int phase1Rows = 0;
  for (auto& r : resumed.convergence) phase1Rows += r.stage == "1" || (r.stage == "2" && r.phase == "1");
  CHECK(phase1Rows == 0);
  CHECK(resumed.stage2.iterations == whole.stage2.iterations);
  CHECK(resumed.stage2.objective == Approx(whole.stage2.objective).epsilon(1e-10));
  CHECK(resumed.design.metrics.at("sim_fit") == Approx(whole.design.metrics.at("sim_fit")).epsilon(1e-9));
  CHECK(loadDesign(o.checkpointPath).stage == "stage2");
}

TEST_CASE("design: feature crossings are pulled harder to their graph nodes; bad ids are input errors") {
  auto dir = weft::test::tempDir("features");
  DesignOptions o = capOptions(dir);
  o.stages = {"1", "2"};
  o.stage2MaxIterationsPerPhase = 16;
  const WeaveGraph g = readGraphObj(o.graphPath);
  auto offNode = [&](const DesignRun& r, int c) { return (r.design.crossings[c].position - g.nodes[r.design.crossings[c].node]).norm(); };
  const DesignRun plain = runDesign(o, nullptr);
  // the crossing that ends farthest from its node without feature weighting
  int worst = 0;
  for (int c = 0; c < (int)plain.design.crossings.size(); ++c)
    if (offNode(plain, c) > offNode(plain, worst)) worst = c;
  REQUIRE(offNode(plain, worst) > 0);
  o.featureCrossings = {worst};
  o.featureMultiplier = 1000;
  const DesignRun featured = runDesign(o, nullptr);
  INFO("crossing " << worst << ": " << offNode(plain, worst) << " -> " << offNode(featured, worst));
  CHECK(offNode(featured, worst) < 0.8 * offNode(plain, worst));  // measured 0.66 (16 evaluations per phase)
  CHECK(featured.design.parameters.at("feature_crossings") == std::vector<int>{worst});
  o.featureCrossings = {(int)plain.design.crossings.size()};
  CHECK_THROWS_AS(runDesign(o, nullptr), InputError);
}

TEST_CASE("design: the stage-II stopping tolerance ends phases earlier and is recorded; automatic by mode") {
  auto dir = weft::test::tempDir("tolerance");
  DesignOptions o = capOptions(dir);
  o.stages = {"1", "2"};
  o.stage2MaxIterationsPerPhase = 40;
  o.stage2Tolerance = 1e-7;
  const DesignRun tight = runDesign(o, nullptr);
  o.stage2Tolerance = 1e-3;
  const DesignRun loose = runDesign(o, nullptr);
  INFO("stage II evaluations: tight " << tight.stage2.iterations << " (" << tight.stage2.status << "), loose "
                                      << loose.stage2.iterations << " (" << loose.stage2.status << ")");
  CHECK(loose.stage2.iterations < tight.stage2.iterations);
  CHECK(loose.stage2.objective >= tight.stage2.objective * (1 - 1e-9));  // stopped earlier, not lower
  CHECK(loose.stage2.objective <= tight.stage2.objective * (1 + 1e-2));  // but close
  CHECK(loose.design.parameters.at("stage2_tolerance").get<double>() == 1e-3);
  // automatic: 1e-6 at a given resolution, 1e-5 with a resolution chosen from the accuracy
  o.stages = {"none"};
  o.stage2Tolerance = 0;
  CHECK(runDesign(o, nullptr).design.parameters.at("stage2_tolerance").get<double>() == kStage2Tolerance);
  o.accuracy = 1e-3;
  CHECK(runDesign(o, nullptr).design.parameters.at("stage2_tolerance").get<double>() == kAccuracyStage2Tolerance);
  o.stage2Tolerance = -1;
  CHECK_THROWS_AS(runDesign(o, nullptr), InputError);
}
