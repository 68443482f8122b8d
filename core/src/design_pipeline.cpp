// The design pipeline (see weft/design_pipeline.hpp): runDesign (inputs, topology design, the
// optimisation of design_optimisation.cpp, metrics), the report, the outputs and the reload check.
#include "weft/design_pipeline.hpp"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <filesystem>
#include <thread>

#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/metrics.hpp"
#include "weft/inverse/flipping.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/sim/design_transfer.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"
#include "weft/timing.hpp"
#include "weft/topology_design.hpp"

#include "design_pipeline_internal.hpp"

namespace weft {
namespace pipeline {

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

nlohmann::json stageJson(const StageReport& s) {
  return {{"ran", s.ran},           {"seconds", s.seconds},     {"cpu_seconds", s.cpuSeconds}, {"iterations", s.iterations},
          {"objective", s.objective}, {"sim_fit", s.simFit}, {"converged", s.converged},
          {"status", s.status}};
}

// A finished stage's outcome into its report (its simFit comes from recordFit); cpu0 = the
// process CPU seconds when the stage started.
void reportStage(StageReport& rep, const inverse::StageResult& r, double cpu0) {
  rep.ran = true;
  rep.seconds = r.seconds;
  rep.cpuSeconds = processCpuSeconds() - cpu0;
  rep.iterations = r.iterations;
  rep.objective = r.objective;
  rep.converged = r.converged;
  rep.status = r.status;
}

void recordFit(DesignRun& run, const SurfaceQuery& surface, StageReport& st) {
  auto corners = ribbonSurfaceCorners(run.design);
  double m = surface.maxDistance(corners);
  st.simFit = m / (run.design.bboxDiagonal > 0 ? run.design.bboxDiagonal : 1);
}

// Copies the model's state into the design (ribbons, crossings, p, x).
void captureModel(DesignRun& run, const sim::WeaveModel& model, const std::string& stage) {
  Design& d = run.design;
  std::vector<DesignRibbon> ribbons = model.extractRibbons();
  d.ribbons = std::move(ribbons);
  for (int c = 0; c < model.numCrossings() && c < (int)d.crossings.size(); ++c) {
    d.crossings[c].position = model.crossingPosition(c);
    d.crossings[c].normal = model.crossingNormal(c);
    d.crossings[c].type = static_cast<int>(model.network().crossings()[c].type);
  }
  const auto& x = model.getDoFs();
  const auto& p = model.getDesign();
  d.x.assign(x.data(), x.data() + x.size());
  d.p.assign(p.data(), p.data() + p.size());
  d.sourceFrames = model.sourceFrames();
  d.stage = stage;
}

StageReport stageFromJson(const nlohmann::json& j) {
  StageReport s;
  s.ran = j.value("ran", false);
  s.seconds = j.value("seconds", 0.0);
  s.cpuSeconds = j.value("cpu_seconds", 0.0);
  s.iterations = j.value("iterations", 0);
  s.objective = j.value("objective", 0.0);
  s.simFit = j.value("sim_fit", 0.0);
  s.converged = j.value("converged", false);
  s.status = j.value("status", std::string());
  return s;
}

nlohmann::json separationJson(const StageSeparation& s) {
  return {{"skipped", s.skipped},
          {"separating_crossings_before", s.separatingBefore},
          {"separating_crossings_after", s.separatingAfter},
          {"max_separation_force_before", s.maxBefore},
          {"max_separation_force_after", s.maxAfter},
          {"total_separation_force_before", s.totalBefore},
          {"total_separation_force_after", s.totalAfter},
          {"normal_threshold", s.threshold},
          {"contact_weight", s.contactWeight}};
}
StageSeparation separationFromJson(const nlohmann::json& j) {
  StageSeparation s;
  s.skipped = j.value("skipped", false);
  s.separatingBefore = j.value("separating_crossings_before", 0);
  s.separatingAfter = j.value("separating_crossings_after", 0);
  s.maxBefore = j.value("max_separation_force_before", 0.0);
  s.maxAfter = j.value("max_separation_force_after", 0.0);
  s.totalBefore = j.value("total_separation_force_before", 0.0);
  s.totalAfter = j.value("total_separation_force_after", 0.0);
  s.threshold = j.value("normal_threshold", 0.0);
  s.contactWeight = j.value("contact_weight", 0.0);
  return s;
}
nlohmann::json stage3Json(const DesignRun& run) {
  nlohmann::json j = stageJson(run.stage3);
  if (run.stage3.ran) j.update(separationJson(run.stage3Separation));
  return j;
}
nlohmann::json stageReportsJson(const DesignRun& run) {
  return {{"stage1", stageJson(run.stage1)}, {"stage2", stageJson(run.stage2)}, {"flip", stageJson(run.flip)},
          {"stage3", stage3Json(run)}, {"refine", stageJson(run.refine)}};
}

// Restores a saved state exactly: the reference frames first, then x (angles are relative to them).
void restoreState(sim::WeaveModel& model, const Design& d) {
  model.setDesign(Eigen::Map<const Eigen::VectorXd>(d.p.data(), (Eigen::Index)d.p.size()));
  if ((int)d.x.size() != model.numSimDofs()) return;
  try {
    if (!d.sourceFrames.empty()) model.setSourceFrames(d.sourceFrames);
  } catch (const std::invalid_argument&) {
    throw InputError("design.json: source_frames do not match this graph and resolution");
  }
  model.setDoFs(Eigen::Map<const Eigen::VectorXd>(d.x.data(), (Eigen::Index)d.x.size()));
}

std::unique_ptr<sim::WeaveModel> buildModel(const RibbonNetwork& net, const DesignOptions& o, double width,
                                            double thickness, int threads) {
  sim::WeaveMaterial mat;
  mat.youngModulus = o.youngModulus;
  mat.poisson = o.poisson;
  mat.width = width;
  mat.thickness = thickness;
  auto modelPtr = std::make_unique<sim::WeaveModel>(net, o.resolution, mat);
  modelPtr->setThreads(threads);
  if (o.variableWidth) sim::applyDensityBasedWidths(*modelPtr, o.widthScale[0], o.widthScale[1]);
  return modelPtr;
}

}  // namespace pipeline

using pipeline::buildModel;
using pipeline::now;
using pipeline::restoreState;
using pipeline::runOptimisation;
using pipeline::stage3Json;
using pipeline::stageJson;
using pipeline::stageReportsJson;

std::vector<int> parseCrossingIds(const std::string& text, const std::string& what) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    size_t used = 0;
    long v = -1;
    try {
      v = std::stol(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || v < 0 || v > 100000000)
      throw InputError(what + ": '" + item + "' is not a crossing id (a comma list of non-negative integers)");
    out.push_back((int)v);
  }
  return out;
}

nlohmann::json designOptionsJson(const DesignOptions& o) {
  nlohmann::json st = nlohmann::json::array();
  for (auto& x : o.stages) st.push_back(x);
  return {{"resolution", o.resolution}, {"accuracy", o.accuracy}, {"width", o.width}, {"thickness", o.thickness}, {"width_mm", o.widthMm},
          {"thickness_mm", o.thicknessMm}, {"size_mm", o.sizeMm}, {"stages", st}, {"threads", o.threads},
          {"young_modulus", o.youngModulus}, {"poisson", o.poisson}, {"variable_width", o.variableWidth},
          {"width_scale", {o.widthScale[0], o.widthScale[1]}}, {"fix_boundary", o.fixBoundary},
          {"feature_crossings", o.featureCrossings}, {"feature_multiplier", o.featureMultiplier},
          {"feature_joint_weight", o.featureJointWeight}, {"initial_design", o.initialDesign},
          {"stage1_rest_length_weight", o.stage1RestLengthWeight}, {"stage1_smoothing_weight", o.stage1SmoothingWeight},
          {"stage2_max_iterations_per_phase", o.stage2MaxIterationsPerPhase}, {"stage2_tolerance", o.stage2Tolerance}, {"init_design", o.initDesign},
          {"stage3_max_iterations", o.stage3MaxIterations}, {"stage3_before_flip", o.stage3BeforeFlip},
          {"both_orders", o.bothOrders},
          {"optimizer", o.optimizer}, {"stage3_optimizer", o.stage3Optimizer}, {"stage3_method", o.stage3Method}, {"stage3_margin", o.stage3Margin},
          {"stage3_initial_penalty", o.stage3InitialPenalty}, {"max_flips", o.maxFlips},
          {"refine_rounds", o.refineRounds}, {"refine_evaluations", o.refineEvaluations}, {"refine_exponent", o.refineExponent},
          {"refine_accumulate", o.refineAccumulate}};
}

std::vector<Eigen::Vector3d> ribbonSurfaceCorners(const Design& d) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& r : d.ribbons) {
    const size_t ne = r.normals.size();
    if (r.points.empty() || ne == 0) continue;
    for (size_t e = 0; e < ne; ++e) {
      const Eigen::Vector3d& a = r.points[e];
      const Eigen::Vector3d& b = r.points[(e + 1) % r.points.size()];
      Eigen::Vector3d t = (b - a).normalized();
      Eigen::Vector3d d2 = r.normals[e];
      Eigen::Vector3d d1 = d2.cross(t).normalized();
      double hw = 0.5 * r.widths[e], ht = 0.5 * d.thickness;
      for (const Eigen::Vector3d* p : {&a, &b})
        for (int sw : {-1, 1})
          for (int st : {-1, 1}) out.push_back(*p + sw * hw * d1 + st * ht * d2);
    }
  }
  return out;
}

DesignRun runDesign(const DesignOptions& options, Progress* progress) {
  const double t0 = now();
  const double cpuStart = processCpuSeconds();
  DesignOptions o = options;  // the resolution may be chosen from the accuracy below
  if (o.accuracy < 0 || !std::isfinite(o.accuracy)) throw InputError("--accuracy: must be a positive number");
  if (o.resolution < 5) throw InputError("--resolution: must be at least 5 edges per segment");
  for (auto& s : o.stages)
    if (s != "1" && s != "2" && s != "3" && s != "flip" && s != "none")
      throw InputError("--stages: unknown stage '" + s + "' (use 1, 2, 3, flip, all or none)");
  if (o.optimizer != "lbfgs" && o.optimizer != "gauss-newton")
    throw InputError("--optimizer: expected lbfgs or gauss-newton, got '" + o.optimizer + "'");
  if (o.stage3Method != "constrained" && o.stage3Method != "penalty")
    throw InputError("--stage3-method: expected constrained or penalty, got '" + o.stage3Method + "'");
  if (o.maxFlips < 0) throw InputError("--max-flips: must be >= 0");
  if (o.refineRounds < 0 || o.refineEvaluations < 1) throw InputError("--refine-rounds / --refine-evaluations: must be >= 0 / >= 1");
  if (!(o.refineExponent >= 0) || !std::isfinite(o.refineExponent)) throw InputError("--refine-exponent: must be a number >= 0");
  if (!(o.stage3InitialPenalty > 0) || !std::isfinite(o.stage3InitialPenalty))
    throw InputError("--stage3-initial-penalty: must be a positive number (a multiple of J)");
  if (!(o.stage3Margin >= 0) || !(o.stage3Margin <= 1))
    throw InputError("--stage3-margin: must be between 0 and 1 (a fraction of the threshold)");
  if (o.stage3Optimizer != "lbfgs" && o.stage3Optimizer != "gauss-newton")
    throw InputError("--stage3-optimizer: expected lbfgs or gauss-newton, got '" + o.stage3Optimizer + "'");
  if (!(o.stage2Tolerance >= 0) || !(o.stage2Tolerance < 1))
    throw InputError("--stage2-tolerance: must be a number in [0, 1) (0 = automatic)");
  if (o.initialDesign != "surface" && o.initialDesign != "straight")
    throw InputError("--initial-design: expected surface or straight, got '" + o.initialDesign + "'");
  DesignRun run;
  run.threads = o.threads > 0 ? o.threads : (int)std::max(1u, std::thread::hardware_concurrency());
  if (progress) progress->report("load", -1, "reading inputs");
  run.target = std::make_shared<TriangleMesh>(readSurfaceObj(o.targetPath));
  WeaveGraph graph = readGraphObj(o.graphPath);
  run.network = std::make_shared<RibbonNetwork>(RibbonNetwork::build(graph, o.graphPath));
  for (int c : o.featureCrossings)
    if (c < 0 || c >= (int)run.network->crossings().size())
      throw InputError("--features: crossing " + std::to_string(c) + " does not exist (the graph has " +
                       std::to_string(run.network->crossings().size()) + " crossings, ids 0.." +
                       std::to_string((int)run.network->crossings().size() - 1) + ")");
  TopologyDesignOptions to;
  Eigen::Vector3d extent = (run.target->V.colwise().maxCoeff() - run.target->V.colwise().minCoeff()).transpose();
  to.extent = extent;
  to.bboxDiagonal = extent.norm();
  double width = o.width > 0 ? o.width : run.network->medianEdgeLength() / 3.0;
  double mmPerUnit = 0;
  if (o.sizeMm > 0) mmPerUnit = o.sizeMm / extent.maxCoeff();
  else if (o.widthMm > 0) mmPerUnit = o.widthMm / width;
  else mmPerUnit = 250.0 / extent.maxCoeff();
  if (o.widthMm > 0 && o.width <= 0) width = o.widthMm / mmPerUnit;
  if (o.accuracy > 0) {
    const double widest = width * (o.variableWidth ? std::max({1.0, o.widthScale[0], o.widthScale[1]}) : 1.0);
    run.resolutionChoice = chooseResolution(*run.network, o.accuracy, 5, 40, widest);
    o.resolution = run.resolutionChoice.resolution;
  }
  if (o.stage2Tolerance == 0) o.stage2Tolerance = o.accuracy > 0 ? kAccuracyStage2Tolerance : kStage2Tolerance;
  to.resolution = o.resolution;
  double thickness = o.thickness > 0 ? o.thickness : (o.thicknessMm > 0 ? o.thicknessMm / mmPerUnit : 0.07 * width);
  to.width = width;
  to.thickness = thickness;
  to.mmPerUnit = mmPerUnit;
  to.inputs = {o.targetPath, hashFile(o.targetPath), o.graphPath, hashFile(o.graphPath)};
  run.design = makeTopologyDesign(*run.network, to);
  {
    nlohmann::json params = designOptionsJson(o);
    params["width"] = width;
    params["thickness"] = thickness;
    run.design.parameters = params;
  }

  bool wantsOptimisation = false;
  for (auto& s : o.stages) if (s != "none") wantsOptimisation = true;
  if (!o.initDesign.empty()) wantsOptimisation = true;  // at least the equilibrium of that design
  if (wantsOptimisation) runOptimisation(run, o, width, thickness, progress);

  run.design.parameters["width"] = width;
  run.design.parameters["thickness"] = thickness;
  run.design.parameters["stage_reports"] = stageReportsJson(run);
  if (progress) progress->report("metrics", -1, "distance to target");
  FitMetrics fit = computeFit(*run.target, ribbonSurfaceCorners(run.design), to.bboxDiagonal);
  run.design.metrics["sim_fit"] = fit.maxRelative;
  run.design.metrics["mean_fit"] = fit.meanRelative;
  run.discretisationError = designDiscretisationError(run.design);
  run.design.metrics["discretisation_error"] = run.discretisationError;
  run.totalSeconds = now() - t0;
  run.totalCpuSeconds = processCpuSeconds() - cpuStart;
  return run;
}

nlohmann::json designReportJson(const DesignRun& run) {
  const auto st = run.network->stats(run.design.resolution);
  double maxSep = 0;
  int separating = 0;
  for (auto& c : run.design.crossings) {
    maxSep = std::max(maxSep, c.separationForce);
    if (c.separationForce > 0) ++separating;
  }
  auto metric = [&](const char* k) {
    auto it = run.design.metrics.find(k);
    return it == run.design.metrics.end() ? 0.0 : it->second;
  };
  nlohmann::json j;
  j["schema"] = "weft.report/1";
  j["crossings"] = st.crossings;
  j["ribbons"] = st.ribbons;
  j["segments"] = st.segments;
  j["sim_dofs"] = st.simDofs;
  j["design_dofs"] = st.designDofs;
  j["resolution"] = run.design.resolution;
  j["discretisation_error"] = run.discretisationError;
  if (run.resolutionChoice.accuracy > 0)
    j["resolution_choice"] = {{"accuracy", run.resolutionChoice.accuracy},
                              {"predicted_error", run.resolutionChoice.predictedError},
                              {"predicted_sag", run.resolutionChoice.predictedSag},
                              {"predicted_twist", run.resolutionChoice.predictedTwist},
                              {"met", run.resolutionChoice.met}};
  j["threads"] = run.threads;
  if (run.initResolution > 0)
    j["transferred_from"] = {{"resolution", run.initResolution},
                             {"equilibrium_converged", run.equilibriumConverged},
                             {"equilibrium_status", run.equilibriumStatus}};
  j["sim_fit"] = metric("sim_fit");
  j["mean_fit"] = metric("mean_fit");
  j["max_separation_force"] = maxSep;
  j["separating_crossings"] = separating;
  j["stage1"] = stageJson(run.stage1);
  j["stage2"] = stageJson(run.stage2);
  j["stage3"] = stage3Json(run);
  j["flip"] = stageJson(run.flip);
  j["refine"] = stageJson(run.refine);
  j["total_seconds"] = run.totalSeconds;
  j["cpu_seconds"] = run.totalCpuSeconds;
  j["last_stage"] = run.design.stage;
  j["width"] = run.design.parameters.value("width", 0.0);
  j["thickness"] = run.design.thickness;
  j["mm_per_unit"] = run.design.mmPerUnit;
  j["over_under_conflicts"] = run.network->conflicts().size();
  j["forces_computed"] = run.forcesComputed;
  j["flipped_crossings"] = run.flippedCrossings;
  j["separating_crossings_before_flip"] = run.separatingBefore;
  return j;
}

void writeDesignOutputs(const DesignRun& run, const std::string& dir) {
  ensureOutputDir(dir);
  // One set: the four files replace the previous ones together or not at all (a full disk while
  // writing weave.obj must not leave a new design.json next to an old report.json).
  FileSetWriter files;
  files.add(dir + "/design.json", designJsonText(run.design));
  files.add(dir + "/report.json", designReportJson(run).dump(1) + "\n");
  std::ostringstream csv;
  csv << "stage,phase,seconds,objective,elastic,target,regularization,smoothing,contact,sim_fit,gradient_norm,"
         "separating_crossings,max_separation_force\n";
  for (auto& r : run.convergence) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "%s,%s,%.6f,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.6g,%d,%.6g\n", r.stage.c_str(),
                  r.phase.c_str(), r.seconds, r.objective, r.elastic, r.target, r.regularization, r.smoothing,
                  r.contact, r.simFit, r.gradientNorm, r.separating, r.maxSeparation);
    csv << buf;
  }
  files.add(dir + "/convergence.csv", csv.str());
  // weave.obj: the ribbon mid-surfaces (x +- w/2 d1), per-vertex distance to the target.
  std::vector<Eigen::Vector3d> verts;
  std::ostringstream faces;
  size_t base = 1;
  for (const auto& r : run.design.ribbons) {
    const size_t np = r.points.size(), ne = r.normals.size();
    if (np == 0 || ne == 0) continue;
    std::vector<Eigen::Vector3d> d1(np, Eigen::Vector3d::Zero());
    std::vector<double> hw(np, 0);
    std::vector<int> cnt(np, 0);
    for (size_t e = 0; e < ne; ++e) {
      size_t a = e, b = (e + 1) % np;
      Eigen::Vector3d t = (r.points[b] - r.points[a]).normalized();
      Eigen::Vector3d w = r.normals[e].cross(t).normalized();
      for (size_t v : {a, b}) { d1[v] += w; hw[v] += 0.5 * r.widths[e]; ++cnt[v]; }
    }
    for (size_t v = 0; v < np; ++v) {
      Eigen::Vector3d w = d1[v].normalized() * (hw[v] / std::max(1, cnt[v]));
      verts.push_back(r.points[v] - w);
      verts.push_back(r.points[v] + w);
    }
    for (size_t e = 0; e < ne; ++e) {
      size_t a = base + 2 * e, b = base + 2 * ((e + 1) % np);
      faces << "f " << a << ' ' << a + 1 << ' ' << b + 1 << '\n' << "f " << a << ' ' << b + 1 << ' ' << b << '\n';
    }
    base += 2 * np;
  }
  std::vector<double> dist = distancesToSurface(*run.target, verts);
  double diag = run.design.bboxDiagonal > 0 ? run.design.bboxDiagonal : 1;
  std::ostringstream os;
  os << "# weft weave: ribbon mid-surfaces; v x y z r g b (colour = distance / bbox diagonal, 0 .. 0.01)\n"
     << "# 'vd' lines give each vertex's distance to the target in model units\n";
  for (size_t i = 0; i < verts.size(); ++i) {
    double u = std::min(1.0, dist[i] / diag / 0.01);
    char buf[160];
    std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g %.3f %.3f %.3f\n", verts[i].x(), verts[i].y(), verts[i].z(), u,
                  0.2 + 0.5 * (1 - u), 1 - u);
    os << buf;
  }
  for (size_t i = 0; i < verts.size(); ++i) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "vd %.9g\n", dist[i]);
    os << buf;
  }
  os << faces.str();
  files.add(dir + "/weave.obj", os.str());
  files.commit();
}

ReloadCheck checkDesignReload(const Design& d) {
  if (hashFile(d.inputs.graph) != d.inputs.graphHash)
    throw InputError(d.inputs.graph, 0, "graph file changed since the design was made (hash mismatch)");
  WeaveGraph graph = readGraphObj(d.inputs.graph);
  RibbonNetwork net = RibbonNetwork::build(graph, d.inputs.graph);
  if (net.crossings().size() != d.crossings.size())
    throw InputError(d.inputs.graph, 0, "graph does not match the design (crossing count)");
  for (size_t c = 0; c < d.crossings.size(); ++c) net.crossings()[c].type = static_cast<CrossingType>(d.crossings[c].type);
  DesignOptions o;
  o.resolution = d.resolution;
  o.youngModulus = d.youngModulus;
  o.poisson = d.poisson;
  const auto& P = d.parameters;
  o.variableWidth = P.value("variable_width", false);
  if (P.contains("width_scale")) { o.widthScale[0] = P["width_scale"][0]; o.widthScale[1] = P["width_scale"][1]; }
  auto model = buildModel(net, o, P.value("width", 0.0), d.thickness, 0);
  if ((int)d.p.size() != model->numDesignDofs() || (int)d.x.size() != model->numSimDofs())
    throw InputError("design has no optimised state to reload (p/x sizes do not match)");
  TriangleMesh target = readSurfaceObj(d.inputs.target);
  auto surface = std::make_shared<SurfaceQuery>(target);
  sim::AttractionSettings att;
  att.weight = 1e-5;
  att.jointWeight = P.value("feature_crossings", std::vector<int>()).empty() ? 0.01 : P.value("feature_joint_weight", 0.01);
  att.featureCrossings = P.value("feature_crossings", std::vector<int>());
  att.featureMultiplier = att.featureCrossings.empty() ? 1.0 : P.value("feature_multiplier", 100.0);
  model->setTarget(surface, att);
  std::vector<Eigen::Vector3d> targets;
  for (const auto& c : net.crossings()) targets.push_back(net.graph().nodes[c.node]);
  model->setCrossingTargets(targets);
  restoreState(*model, d);
  ReloadCheck rc;
  rc.gradientNorm = model->gradientX().norm();
  std::vector<std::vector<Eigen::Vector3d>> before;
  for (int s = 0; s < model->numSegments(); ++s) before.push_back(model->segmentPoints(s));
  sim::EquilibriumOptions eo;
  if (P.value("fix_boundary", false))
    for (int c = 0; c < model->numCrossings(); ++c)
      if (net.crossings()[c].valence < 4)
        for (int k = 0; k < 3; ++k) eo.fixedVariables.push_back(model->crossingDofOffset(c) + k);
  sim::EquilibriumResult er = sim::solveEquilibrium(*model, eo);
  rc.converged = er.converged;
  rc.newtonIterations = er.iterations;
  for (int s = 0; s < model->numSegments(); ++s)
    for (size_t k = 0; k < before[s].size(); ++k)
      rc.maxPointDeviation = std::max(rc.maxPointDeviation, (model->segmentPoints(s)[k] - before[s][k]).norm());
  return rc;
}

}  // namespace weft
