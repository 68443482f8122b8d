// The optimisation part of the design pipeline (runDesign, weft/design_pipeline.hpp): the stages
// I, II, flipping, III and the fit refinement on one WeaveModel, as a list of stages run by one
// generic step that skips a stage already finished by the checkpoint being resumed, runs it,
// reports it (time, CPU time, iterations, objective, status, sim_fit), copies the model into the
// design and writes a checkpoint named after it. Stage sequence 1, 2, 3, flip (or 1, 2, flip, 3
// without stage3BeforeFlip), then the refinement; with bothOrders the two orders of 3 and flip are
// compared from the same stage-II state. Model units.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "design_pipeline_internal.hpp"
#include "weft/errors.hpp"
#include "weft/inverse/flipping.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/metrics.hpp"
#include "weft/sim/design_transfer.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/surface_query.hpp"
#include "weft/timing.hpp"

namespace weft::pipeline {
namespace {

class Optimisation {
 public:
  Optimisation(DesignRun& run, const DesignOptions& o, double width, double thickness, Progress* progress)
      : m_run(run), m_o(o), m_width(width), m_thickness(thickness), m_progress(progress) {}
  void run();

 private:
  // One stage of the sequence: its checkpoint name, whether the options ask for it, and its body,
  // which runs it and returns its report (filled but for sim_fit).
  struct Stage {
    const char* name;
    bool (Optimisation::*selected)() const;
    StageReport& (Optimisation::*body)(double cpu0);
    bool namesResult;  // becomes the design's stage when it runs (stages I and II: see run())
  };
  static const Stage kStage1, kStage2, kFlip, kStage3, kRefine;
  // The generic step: skipped when finished by the resumed checkpoint or not selected; else run,
  // report, capture, checkpoint. Returns whether it ran.
  bool step(const Stage& s);

  void setUp();
  // --init / --resume: over/under and state from an earlier design (another resolution: its rest
  // shape moved to this one, the state re-solved below)
  void adopt(const Design& d, const std::string& what);
  void resumeOrInit();
  void readStage2Progress();
  void checkpoint(const std::string& stage, const nlohmann::json& extra = nlohmann::json::object());
  void record(const inverse::IterationRecord& r);
  // no stage I: the equilibrium of the adopted (or initial) design
  void settleEquilibrium();
  inverse::Stage2Options stage2Options() const;
  // sim_fit of a model state (ribbon corners, this run's diagonal and thickness)
  std::function<double(const sim::WeaveModel&)> simFitMeasure() const;
  int orderIndex(const std::string& st) const;
  bool done(const std::string& st) const { return orderIndex(st) <= m_doneIndex; }

  bool wantStage1() const { return m_o.stages.count("1") > 0; }
  bool wantStage2() const { return m_o.stages.count("2") > 0; }
  bool wantFlip() const { return m_o.stages.count("flip") > 0; }
  bool wantStage3() const { return m_o.stages.count("3") > 0; }
  bool wantRefine() const { return m_o.refineRounds > 0 && m_o.stages.count("2"); }
  StageReport& runStage1(double cpu0);
  StageReport& runStage2(double cpu0);
  StageReport& runFlip(double cpu0);
  StageReport& runStage3(double cpu0);
  StageReport& runRefine(double cpu0);

  // Both orders (DesignOptions::bothOrders): the state a branch ends in, to compare and restore.
  struct Branch {
    Eigen::VectorXd p, x;
    std::vector<double> frames;
    std::vector<CrossingType> types;
    StageReport stage3, flip;
    std::vector<int> flipped;
    int separatingBefore = 0;
    StageSeparation separation;
    std::vector<ConvergenceRow> rows;
    std::string lastStage;
    double simFit = 0;
    int separating = 0;
  };
  void takeBranch(Branch& b);
  void restoreBranch(const Branch& b);
  // after stage III then flipping from `start`: flipping then stage III from it, keep the better
  void compareOrders(const Branch& start);
  void finish();

  DesignRun& m_run;
  const DesignOptions& m_o;
  double m_width, m_thickness;
  Progress* m_progress;
  std::shared_ptr<SurfaceQuery> m_surface;
  std::unique_ptr<sim::WeaveModel> m_modelPtr;
  sim::WeaveModel* m_model = nullptr;
  sim::AttractionSettings m_att;
  std::vector<Eigen::Vector3d> m_targets;
  std::string m_doneStage;  // the resumed checkpoint's stage
  bool m_resampled = false;  // adopted from another resolution: x not restored (continuation)
  nlohmann::json m_resumed = nlohmann::json::object();  // the checkpoint's parameters, when resuming
  inverse::Stage2Progress m_stage2Resume;  // stage II interrupted after a phase: where to continue
  bool m_suppressCheckpoints = false;  // while the second stage order runs (compareOrders)
  std::vector<int> m_fixedDofs;
  double m_t0 = 0, m_liveFitAt = -1e300;
  sim::EquilibriumOptions m_eo;
  std::vector<std::string> m_order;
  int m_doneIndex = -1;
  std::string m_lastStage;
  inverse::IterationCallback m_recordCallback = [this](const inverse::IterationRecord& r) { record(r); };
};

const Optimisation::Stage Optimisation::kStage1{"stage1", &Optimisation::wantStage1, &Optimisation::runStage1, false};
const Optimisation::Stage Optimisation::kStage2{"stage2", &Optimisation::wantStage2, &Optimisation::runStage2, false};
const Optimisation::Stage Optimisation::kFlip{"flip", &Optimisation::wantFlip, &Optimisation::runFlip, true};
const Optimisation::Stage Optimisation::kStage3{"stage3", &Optimisation::wantStage3, &Optimisation::runStage3, true};
const Optimisation::Stage Optimisation::kRefine{"refine", &Optimisation::wantRefine, &Optimisation::runRefine, true};

bool Optimisation::step(const Stage& s) {
  if (done(s.name) || !(this->*s.selected)()) return false;
  const double cpu0 = processCpuSeconds();
  StageReport& rep = (this->*s.body)(cpu0);
  captureModel(m_run, *m_model, s.name);
  recordFit(m_run, *m_surface, rep);
  if (s.namesResult) m_lastStage = s.name;
  checkpoint(s.name);
  return true;
}

void Optimisation::run() {
  setUp();
  resumeOrInit();
  readStage2Progress();
  if (m_o.fixBoundary)
    for (int c = 0; c < m_model->numCrossings(); ++c)
      if (m_run.network->crossings()[c].valence < 4)
        for (int k = 0; k < 3; ++k) m_fixedDofs.push_back(m_model->crossingDofOffset(c) + k);
  m_t0 = now();
  m_eo.fixedVariables = m_fixedDofs;
  // a checkpoint names the last finished stage, and --resume skips it and everything before it
  m_order = m_o.stage3BeforeFlip ? std::vector<std::string>{"stage1", "stage2", "stage3", "flip", "refine"}
                                 : std::vector<std::string>{"stage1", "stage2", "flip", "stage3", "refine"};
  m_doneIndex = orderIndex(m_doneStage);
  // else: the checkpoint holds a stage-II phase's equilibrium, from which the next phase starts
  if (!step(kStage1) && m_stage2Resume.phasesDone == 0) settleEquilibrium();
  step(kStage2);
  m_lastStage = m_doneStage;
  if (m_run.stage2.ran && !done("stage2")) m_lastStage = "stage2";
  else if (m_run.stage1.ran && m_lastStage.empty()) m_lastStage = "stage1";
  // Both orders (DesignOptions::bothOrders): stage III then flipping as below, and, when stage III
  // had separating crossings to close, flipping then stage III from the same stage-II state; the
  // design with the lower sim_fit is kept (docs/inverse.md "Stage order").
  const bool tryBoth = m_o.bothOrders && m_o.stage3BeforeFlip && wantStage3() && wantFlip() && !done("stage3") &&
                       !done("flip");
  Branch start;
  if (tryBoth) takeBranch(start);
  for (const std::string& st : m_order) {
    if (st == "flip") step(kFlip);
    if (st == "stage3") step(kStage3);
  }
  if (tryBoth && m_run.stage3.ran && !m_run.stage3Separation.skipped) compareOrders(start);
  step(kRefine);
  finish();
}

void Optimisation::setUp() {
  m_surface = std::make_shared<SurfaceQuery>(*m_run.target);
  m_modelPtr = buildModel(*m_run.network, m_o, m_width, m_thickness, m_run.threads);
  m_model = m_modelPtr.get();
  sim::WeaveModel& model = *m_model;
  const DesignOptions& o = m_o;
  m_att.weight = 100;
  m_att.jointWeight = o.featureCrossings.empty() ? 0.01 : o.featureJointWeight;
  m_att.holdClosestPointsFixed = true;
  m_att.featureCrossings = o.featureCrossings;
  m_att.featureMultiplier = o.featureCrossings.empty() ? 1.0 : o.featureMultiplier;
  model.setTarget(m_surface, m_att);
  for (const auto& c : m_run.network->crossings()) m_targets.push_back(m_run.network->graph().nodes[c.node]);
  model.setCrossingTargets(m_targets);
  if (o.initialDesign == "surface") inverse::initializeDesignFromSurface(model, *m_surface);
  model.setAttractionWeight(1e-5);
}

void Optimisation::adopt(const Design& d, const std::string& what) {
  sim::WeaveModel& model = *m_model;
  const DesignOptions& o = m_o;
  // a design made at another resolution: its rest shape is moved to this one (the state re-solved)
  const bool otherResolution = d.resolution != o.resolution && !d.p.empty();
  std::unique_ptr<sim::WeaveModel> source;
  if (otherResolution) {
    DesignOptions os = o;
    os.resolution = d.resolution;
    source = buildModel(*m_run.network, os, m_width, m_thickness, 1);
  }
  const sim::WeaveModel& shape = otherResolution ? *source : model;
  if ((int)d.p.size() != shape.numDesignDofs())
    throw InputError(what, 0, "design has " + std::to_string(d.p.size()) + " design variables, this graph at resolution " +
                                  std::to_string(shape.resolution()) + " needs " + std::to_string(shape.numDesignDofs()));
  // over/under as in that design (flips made by the flip stage or in the UI), then its state
  for (int c = 0; c < model.numCrossings() && c < (int)d.crossings.size(); ++c) {
    const auto t = static_cast<CrossingType>(d.crossings[c].type);
    if (model.network().crossings()[c].type == t) continue;
    model.setCrossingType(c, t);
    m_run.network->crossings()[c].type = t;
  }
  if (!otherResolution) {
    restoreState(model, d);
    return;
  }
  source->setDesign(Eigen::Map<const Eigen::VectorXd>(d.p.data(), (Eigen::Index)d.p.size()));
  model.setDesign(sim::transferDesign(*source, model));
  m_resampled = true;
  m_run.initResolution = d.resolution;
}

void Optimisation::resumeOrInit() {
  const DesignOptions& o = m_o;
  DesignRun& run = m_run;
  if (o.resume && !o.checkpointPath.empty() && std::filesystem::exists(o.checkpointPath)) {
    Design cp = loadDesign(o.checkpointPath);
    adopt(cp, o.checkpointPath);  // with the checkpointed over/under (flips before it)
    m_doneStage = cp.stage;
    if (cp.parameters.is_object()) m_resumed = cp.parameters;
    auto reports = cp.parameters.value("stage_reports", nlohmann::json::object());
    if (reports.contains("stage1")) run.stage1 = stageFromJson(reports["stage1"]);
    if (reports.contains("stage2")) run.stage2 = stageFromJson(reports["stage2"]);
    if (reports.contains("flip")) run.flip = stageFromJson(reports["flip"]);
    if (reports.contains("refine")) run.refine = stageFromJson(reports["refine"]);
    if (reports.contains("stage3")) {
      run.stage3 = stageFromJson(reports["stage3"]);
      run.stage3Separation = separationFromJson(reports["stage3"]);
    }
    run.flippedCrossings = cp.parameters.value("flipped_crossings", std::vector<int>());
    run.separatingBefore = cp.parameters.value("separating_before_flip", 0);
  } else if (!o.initDesign.empty()) {
    adopt(loadDesign(o.initDesign), o.initDesign);
  }
}

void Optimisation::readStage2Progress() {
  if (!m_resumed.contains("stage2_progress")) return;
  const nlohmann::json& g = m_resumed["stage2_progress"];
  inverse::Stage2Progress& r = m_stage2Resume;
  r.phasesDone = g.value("phases_done", 0);
  r.e0 = g.value("e0", 1.0);
  r.l0 = g.value("l0", 1.0);
  r.rl0 = g.value("rl0", 1.0);
  r.targetWeight = g.value("target_weight", 0.0);
  r.evaluations = g.value("evaluations", 0);
  r.seconds = g.value("seconds", 0.0);
  r.converged = g.value("converged", true);
  if (r.phasesDone < 0 || !(r.targetWeight > 0) || !(r.e0 > 0) || !(r.l0 > 0) || !(r.rl0 > 0))
    throw InputError(m_o.checkpointPath, 0, "stage2_progress: bad values");
}

void Optimisation::checkpoint(const std::string& stage, const nlohmann::json& extra) {
  if (m_o.checkpointPath.empty() || m_suppressCheckpoints) return;
  captureModel(m_run, *m_model, stage);
  Design d = m_run.design;
  d.parameters = designOptionsJson(m_o);
  d.parameters["stage_reports"] = stageReportsJson(m_run);
  d.parameters["flipped_crossings"] = m_run.flippedCrossings;
  d.parameters["separating_before_flip"] = m_run.separatingBefore;
  for (auto it = extra.begin(); it != extra.end(); ++it) d.parameters[it.key()] = it.value();
  saveDesign(d, m_o.checkpointPath);
}

void Optimisation::record(const inverse::IterationRecord& r) {
  ConvergenceRow row;
  row.stage = r.stage; row.phase = r.phase; row.seconds = now() - m_t0; row.objective = r.objective;
  row.elastic = r.elastic; row.target = r.target; row.regularization = r.regularization;
  row.smoothing = r.smoothing; row.contact = r.contact; row.simFit = r.simFit; row.gradientNorm = r.gradientNorm;
  row.separating = r.separating; row.maxSeparation = r.maxSeparation;
  m_run.convergence.push_back(row);
  if (m_o.onIteration) {
    if (!(row.simFit > 0) && now() - m_liveFitAt > 0.5) {  // live sim_fit, at most every 0.5 s
      Design live;
      live.thickness = m_run.design.thickness;
      live.ribbons = m_model->extractRibbons();
      row.simFit = m_surface->maxDistance(ribbonSurfaceCorners(live)) /
                   (m_run.design.bboxDiagonal > 0 ? m_run.design.bboxDiagonal : 1);
      m_liveFitAt = now();
    }
    m_o.onIteration(row);
  }
}

int Optimisation::orderIndex(const std::string& st) const {
  for (size_t k = 0; k < m_order.size(); ++k)
    if (m_order[k] == st) return (int)k;
  return -1;
}

void Optimisation::settleEquilibrium() {
  sim::WeaveModel& model = *m_model;
  if (m_resampled) {
    // from the straight state to the transferred rest shape: the stage-II attraction schedule
    // as a continuation (a weak attraction alone can settle on another branch)
    for (double w : {100.0, std::pow(10.0, -1.5)}) {
      model.setAttractionWeight(w);
      sim::solveEquilibrium(model, m_eo);
    }
    model.setAttractionWeight(1e-5);
  }
  sim::EquilibriumResult er = sim::solveEquilibrium(model, m_eo);
  if (m_resampled) {
    m_run.equilibriumConverged = er.converged || er.gradientNorm < 1e-7;
    m_run.equilibriumStatus = er.status;
  }
}

inverse::Stage2Options Optimisation::stage2Options() const {
  const DesignOptions& o = m_o;
  inverse::Stage2Options s2;
  s2.fixedDofs = m_fixedDofs;
  s2.featureCrossings = o.featureCrossings;
  s2.featureMultiplier = o.featureCrossings.empty() ? 1.0 : o.featureMultiplier;
  s2.jointWeight = m_att.jointWeight;
  s2.maxIterationsPerPhase = o.stage2MaxIterationsPerPhase;
  s2.relativeTolerance = o.stage2Tolerance;
  s2.timeBudgetSeconds = o.timeBudgetSeconds;
  s2.optimizer = o.optimizer == "lbfgs" ? inverse::DesignOptimizer::Lbfgs : inverse::DesignOptimizer::GaussNewton;
  // stage II reports its sim_fit at start and end, and says so when it ended worse
  s2.simFit = simFitMeasure();
  return s2;
}

std::function<double(const sim::WeaveModel&)> Optimisation::simFitMeasure() const {
  const double diagonal = m_run.design.bboxDiagonal > 0 ? m_run.design.bboxDiagonal : 1;
  const double thick = m_run.design.thickness;
  const SurfaceQuery& surface = *m_surface;
  return [&surface, diagonal, thick](const sim::WeaveModel& m) {
    Design live;
    live.thickness = thick;
    live.ribbons = m.extractRibbons();
    return surface.maxDistance(ribbonSurfaceCorners(live)) / diagonal;
  };
}

StageReport& Optimisation::runStage1(double cpu0) {
  const DesignOptions& o = m_o;
  inverse::Stage1Options s1;
  s1.restLengthWeight = o.stage1RestLengthWeight;
  s1.smoothingWeight = o.stage1SmoothingWeight;
  s1.maxIterations = o.stage1MaxIterations;
  if (o.stage1Solver == "cholmod") s1.solver = sim::LinearSolverKind::Cholmod;
  else if (o.stage1Solver == "ldlt") s1.solver = sim::LinearSolverKind::SimplicialLDLT;
  else if (o.stage1Solver == "supernodal") s1.solver = sim::LinearSolverKind::Supernodal;
  s1.extraFixedDofs = m_fixedDofs;
  inverse::StageResult r = inverse::runStage1(*m_model, s1, m_recordCallback, m_progress);
  // release the pins: the true equilibrium of the stage-I design
  sim::EquilibriumResult er = sim::solveEquilibrium(*m_model, m_eo);
  if (!er.converged && er.gradientNorm < 1e-7) er.converged = true;  // stalled at the energy's precision
  StageReport& rep = m_run.stage1;
  rep.ran = true;
  rep.seconds = r.seconds + er.seconds;
  rep.cpuSeconds = processCpuSeconds() - cpu0;
  rep.iterations = r.iterations;
  rep.objective = r.objective;
  rep.converged = r.converged && er.converged;
  rep.status = r.status + (er.converged ? "" : "; equilibrium: " + er.status);
  return rep;
}

StageReport& Optimisation::runStage2(double cpu0) {
  inverse::Stage2Options s2 = stage2Options();
  s2.resume = m_stage2Resume;
  const std::string before = m_run.stage1.ran ? "stage1" : (m_doneStage.empty() ? "equilibrium" : m_doneStage);
  s2.onPhaseEnd = [&](const inverse::Stage2Progress& pg) {
    // a checkpoint inside stage II: the stage before it is the last finished one
    checkpoint(before, {{"stage2_progress",
                         {{"phases_done", pg.phasesDone}, {"e0", pg.e0}, {"l0", pg.l0}, {"rl0", pg.rl0},
                          {"target_weight", pg.targetWeight}, {"evaluations", pg.evaluations},
                          {"seconds", pg.seconds}, {"converged", pg.converged}}}});
  };
  inverse::StageResult r = inverse::runStage2(*m_model, m_surface, m_targets, s2, m_recordCallback, m_progress);
  reportStage(m_run.stage2, r, cpu0);
  return m_run.stage2;
}

StageReport& Optimisation::runFlip(double cpu0) {
  const DesignOptions& o = m_o;
  sim::WeaveModel& model = *m_model;
  inverse::FlipOptions fo;
  fo.fixedDofs = m_fixedDofs;
  fo.maxFlips = o.maxFlips;
  fo.maxTrials = (5 * o.maxFlips + 1) / 2;
  inverse::FlipResult fr = inverse::runFlipping(model, fo, m_progress);
  if (!fr.flipped.empty() && o.stages.count("2")) {
    // as the authors do after flipping: a short single-phase stage II at the final attraction
    // weight, so the rest shapes follow the new over/under
    inverse::Stage2Options s2 = stage2Options();
    s2.attractionSchedule = {1e-5};
    s2.maxIterationsPerPhase = std::min(50, o.stage2MaxIterationsPerPhase);
    inverse::StageResult r = inverse::runStage2(model, m_surface, m_targets, s2, m_recordCallback, m_progress);
    fr.stage.seconds += r.seconds;
    inverse::SeparationSummary after = inverse::separationForces(model);
    fr.stage.status += "; re-optimised (stage II, final phase, " + std::to_string(r.iterations) +
                       " evaluations): separating crossings " + std::to_string(after.separating);
    fr.stage.objective = after.total;
  }
  reportStage(m_run.flip, fr.stage, cpu0);
  m_run.flippedCrossings = fr.flipped;
  m_run.separatingBefore = fr.before.separating;
  for (int c : fr.flipped) m_run.network->crossings()[c].type = model.network().crossings()[c].type;
  return m_run.flip;
}

StageReport& Optimisation::runStage3(double cpu0) {
  const DesignOptions& o = m_o;
  inverse::Stage3Options s3;
  s3.design = stage2Options();
  s3.maxIterations = o.stage3MaxIterations;
  s3.optimizer = o.stage3Optimizer == "gauss-newton" ? inverse::DesignOptimizer::GaussNewton : inverse::DesignOptimizer::Lbfgs;
  s3.method = o.stage3Method == "penalty" ? inverse::Stage3Method::Penalty : inverse::Stage3Method::Constrained;
  s3.marginFraction = o.stage3Margin;
  s3.initialPenaltyRatio = o.stage3InitialPenalty;
  inverse::Stage3Result r = inverse::runStage3(*m_model, m_surface, m_targets, s3, m_recordCallback, m_progress);
  reportStage(m_run.stage3, r.stage, cpu0);
  StageSeparation& sp = m_run.stage3Separation;
  sp.skipped = r.skipped;
  sp.separatingBefore = r.before.separating;
  sp.separatingAfter = r.after.separating;
  sp.maxBefore = r.before.max;
  sp.maxAfter = r.after.max;
  sp.totalBefore = r.before.total;
  sp.totalAfter = r.after.total;
  sp.threshold = r.threshold;
  sp.contactWeight = r.contactWeight;
  return m_run.stage3;
}

StageReport& Optimisation::runRefine(double cpu0) {
  const DesignOptions& o = m_o;
  inverse::FitRefinementOptions fo;
  fo.design = stage2Options();
  fo.rounds = o.refineRounds;
  fo.evaluationsPerRound = o.refineEvaluations;
  fo.exponent = o.refineExponent;
  fo.accumulate = o.refineAccumulate;
  fo.simFit = simFitMeasure();
  inverse::FitRefinementResult r =
      inverse::runFitRefinement(*m_model, m_surface, m_targets, fo, m_recordCallback, m_progress);
  reportStage(m_run.refine, r.stage, cpu0);
  return m_run.refine;
}

void Optimisation::takeBranch(Branch& b) {
  const sim::WeaveModel& model = *m_model;
  b.p = model.getDesign();
  b.x = model.getDoFs();
  b.frames = model.sourceFrames();
  b.types.clear();
  for (int c = 0; c < model.numCrossings(); ++c) b.types.push_back(model.network().crossings()[c].type);
  b.stage3 = m_run.stage3;
  b.flip = m_run.flip;
  b.flipped = m_run.flippedCrossings;
  b.separatingBefore = m_run.separatingBefore;
  b.separation = m_run.stage3Separation;
  b.rows = m_run.convergence;
  b.lastStage = m_lastStage;
}

void Optimisation::restoreBranch(const Branch& b) {
  sim::WeaveModel& model = *m_model;
  for (int c = 0; c < model.numCrossings(); ++c) {
    if (model.network().crossings()[c].type != b.types[c]) model.setCrossingType(c, b.types[c]);
    m_run.network->crossings()[c].type = b.types[c];
  }
  model.setDesign(b.p);
  model.setSourceFrames(b.frames);
  model.setDoFs(b.x);
  m_run.stage3 = b.stage3;
  m_run.flip = b.flip;
  m_run.flippedCrossings = b.flipped;
  m_run.separatingBefore = b.separatingBefore;
  m_run.stage3Separation = b.separation;
  m_run.convergence = b.rows;
  m_lastStage = b.lastStage;
}

void Optimisation::compareOrders(const Branch& start) {
  DesignRun& run = m_run;
  Branch first;
  takeBranch(first);
  first.simFit = run.flip.simFit;  // the flip stage ran last
  first.separating = inverse::separationForces(*m_model).separating;
  const StageReport firstStage3 = run.stage3, firstFlip = run.flip;
  restoreBranch(start);
  m_suppressCheckpoints = true;  // the first order's final checkpoint stays until one is chosen
  step(kFlip);
  step(kStage3);
  m_suppressCheckpoints = false;
  Branch second;
  takeBranch(second);
  second.simFit = run.stage3.simFit;
  second.separating = inverse::separationForces(*m_model).separating;
  // fewer separating crossings first, then the fit
  const bool keepSecond = second.separating < first.separating ||
                          (second.separating == first.separating && second.simFit < first.simFit);
  char note[240];
  std::snprintf(note, sizeof note,
                "; stage order: stage III then flipping sim_fit %.5f (%d separating), flipping then stage III "
                "%.5f (%d): kept %s",
                first.simFit, first.separating, second.simFit, second.separating,
                keepSecond ? "flipping first" : "stage III first");
  if (!keepSecond) {
    restoreBranch(first);
    // the other order's cost is part of this run
    run.stage3.seconds += second.stage3.seconds + second.flip.seconds;
    run.stage3.cpuSeconds += second.stage3.cpuSeconds + second.flip.cpuSeconds;
  } else {
    run.stage3.seconds += firstStage3.seconds + firstFlip.seconds;
    run.stage3.cpuSeconds += firstStage3.cpuSeconds + firstFlip.cpuSeconds;
  }
  run.stage3.status += note;
  captureModel(run, *m_model, "flip");
  checkpoint("flip");
}

void Optimisation::finish() {
  m_run.network->recheckAlternation();
  captureModel(m_run, *m_model, m_lastStage.empty() ? "equilibrium" : m_lastStage);
  inverse::SeparationSummary sep = inverse::separationForces(*m_model);
  for (size_t c = 0; c < sep.normalForce.size() && c < m_run.design.crossings.size(); ++c)
    m_run.design.crossings[c].separationForce = sep.normalForce[c];
  m_run.forcesComputed = true;
}

}  // namespace

void runOptimisation(DesignRun& run, const DesignOptions& o, double width, double thickness, Progress* progress) {
  Optimisation(run, o, width, thickness, progress).run();
}

}  // namespace weft::pipeline
