// Over/under edits of an optimised design with an equilibrium re-solve (see weft/design_edit.hpp).
// The model is rebuilt exactly as checkDesignReload does (design_pipeline.cpp): same material,
// widths, attraction (weight 1e-5, the last stage-II phase), crossing targets and fixed boundary;
// the saved reference frames first, then x, so the rebuilt state is the saved equilibrium.
#include "weft/design_edit.hpp"

#include <chrono>
#include <map>

#include "weft/errors.hpp"
#include "weft/inverse/flipping.hpp"
#include "weft/metrics.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

namespace weft {
namespace {

double nowSeconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

struct Rebuilt {
  std::unique_ptr<RibbonNetwork> network;
  std::unique_ptr<sim::WeaveModel> model;
  std::vector<int> fixedDofs;
};

Rebuilt rebuild(const Design& d, const DesignEditInputs& in) {
  if (!designIsEditable(d))
    throw InputError("flip: the design has no optimised state (run stage I first)");
  if (in.graphPath.empty()) throw InputError("flip: the design's graph file is not available");
  if (!d.inputs.graphHash.empty() && hashFile(in.graphPath) != d.inputs.graphHash)
    throw InputError(in.graphPath, 0, "graph file changed since the design was made (hash mismatch)");
  Rebuilt r;
  WeaveGraph graph = readGraphObj(in.graphPath);
  r.network = std::make_unique<RibbonNetwork>(RibbonNetwork::build(graph, in.graphPath));
  RibbonNetwork& net = *r.network;
  if (net.crossings().size() != d.crossings.size())
    throw InputError(in.graphPath, 0, "graph does not match the design (crossing count)");
  for (size_t c = 0; c < d.crossings.size(); ++c) net.crossings()[c].type = static_cast<CrossingType>(d.crossings[c].type);
  const auto& P = d.parameters;
  sim::WeaveMaterial mat;
  mat.youngModulus = d.youngModulus;
  mat.poisson = d.poisson;
  mat.width = P.value("width", 0.0);
  mat.thickness = d.thickness;
  r.model = std::make_unique<sim::WeaveModel>(net, d.resolution, mat);
  sim::WeaveModel& m = *r.model;
  m.setThreads(in.threads);
  if (P.value("variable_width", false)) {
    double s0 = 1, s1 = 1;
    if (P.contains("width_scale")) s0 = P["width_scale"][0], s1 = P["width_scale"][1];
    sim::applyDensityBasedWidths(m, s0, s1);
  }
  if ((int)d.p.size() != m.numDesignDofs() || (int)d.x.size() != m.numSimDofs())
    throw InputError("flip: the design's state does not match its graph at resolution " + std::to_string(d.resolution));
  sim::AttractionSettings att;
  att.weight = 1e-5;
  att.featureCrossings = P.value("feature_crossings", std::vector<int>());
  att.jointWeight = att.featureCrossings.empty() ? 0.01 : P.value("feature_joint_weight", 0.01);
  att.featureMultiplier = att.featureCrossings.empty() ? 1.0 : P.value("feature_multiplier", 100.0);
  if (in.target) m.setTarget(std::make_shared<SurfaceQuery>(*in.target), att);
  else m.setAttraction(att);
  std::vector<Eigen::Vector3d> targets;
  for (const auto& c : net.crossings()) targets.push_back(net.graph().nodes[c.node]);
  m.setCrossingTargets(targets);
  m.setDesign(Eigen::Map<const Eigen::VectorXd>(d.p.data(), (Eigen::Index)d.p.size()));
  try {
    if (!d.sourceFrames.empty()) m.setSourceFrames(d.sourceFrames);
  } catch (const std::invalid_argument&) {
    throw InputError("design.json: source_frames do not match this graph and resolution");
  }
  m.setDoFs(Eigen::Map<const Eigen::VectorXd>(d.x.data(), (Eigen::Index)d.x.size()));
  if (P.value("fix_boundary", false))
    for (int c = 0; c < m.numCrossings(); ++c)
      if (net.crossings()[c].valence < 4)
        for (int k = 0; k < 3; ++k) r.fixedDofs.push_back(m.crossingDofOffset(c) + k);
  return r;
}

// The model's state into the design (as the pipeline's captureModel), plus forces and the fit.
void capture(CrossingEditResult& res, const Design& before, const sim::WeaveModel& m, const DesignEditInputs& in) {
  Design& d = res.design;
  d = before;
  d.ribbons = m.extractRibbons();
  for (int c = 0; c < m.numCrossings() && c < (int)d.crossings.size(); ++c) {
    d.crossings[c].position = m.crossingPosition(c);
    d.crossings[c].normal = m.crossingNormal(c);
    d.crossings[c].type = static_cast<int>(m.network().crossings()[c].type);
  }
  const auto& x = m.getDoFs();
  const auto& p = m.getDesign();
  d.x.assign(x.data(), x.data() + x.size());
  d.p.assign(p.data(), p.data() + p.size());
  d.sourceFrames = m.sourceFrames();
  inverse::SeparationSummary sep = inverse::separationForces(m);
  for (size_t c = 0; c < sep.normalForce.size() && c < d.crossings.size(); ++c)
    d.crossings[c].separationForce = sep.normalForce[c];
  res.separating = sep.separating;
  res.maxSeparation = sep.max;
  if (in.target) {
    FitMetrics fit = computeFit(*in.target, ribbonSurfaceCorners(d), d.bboxDiagonal > 0 ? d.bboxDiagonal : 1);
    d.metrics["sim_fit"] = fit.maxRelative;
    d.metrics["mean_fit"] = fit.meanRelative;
  }
  res.flipped.clear();
  for (size_t c = 0; c < d.crossings.size() && c < before.crossings.size(); ++c)
    if (d.crossings[c].type != before.crossings[c].type) res.flipped.push_back(d.crossings[c].id);
  nlohmann::json& log = d.parameters["manual_flips"];
  if (!log.is_array()) log = nlohmann::json::array();
  for (int id : res.flipped) log.push_back(id);
}

}  // namespace

bool designIsEditable(const Design& d) { return !d.p.empty() && !d.x.empty() && !d.crossings.empty(); }

CrossingEditResult flipCrossingsAndSolve(const Design& d, const std::vector<int>& ids, const DesignEditInputs& in,
                                         Progress* progress) {
  const double t0 = nowSeconds();
  std::map<int, int> index;
  for (size_t c = 0; c < d.crossings.size(); ++c) index[d.crossings[c].id] = (int)c;
  for (int id : ids)
    if (!index.count(id))
      throw InputError("flip: no crossing " + std::to_string(id) + " (the design has " +
                       std::to_string(d.crossings.size()) + ")");
  if (progress) progress->report("flip", -1, "rebuilding the simulation");
  Rebuilt r = rebuild(d, in);
  sim::WeaveModel& m = *r.model;
  for (int id : ids) {
    int c = index[id];
    CrossingType old = m.network().crossings()[c].type;
    m.setCrossingType(c, old == CrossingType::AOverB ? CrossingType::BOverA : CrossingType::AOverB);
  }
  if (progress && progress->cancelled()) throw Cancelled();
  if (progress) progress->report("flip", -1, "re-solving the equilibrium");
  sim::EquilibriumOptions eo;
  eo.fixedVariables = r.fixedDofs;
  sim::EquilibriumResult er = sim::solveEquilibrium(m, eo);
  CrossingEditResult res;
  res.converged = er.converged || er.gradientNorm < 1e-7;  // as the flip stage: stalled at the energy's precision
  res.newtonIterations = er.iterations;
  res.gradientNorm = er.gradientNorm;
  res.status = res.converged ? "equilibrium converged in " + std::to_string(er.iterations) + " Newton iterations"
                             : "equilibrium: " + er.status;
  m.updateSourceFrames();
  capture(res, d, m, in);
  res.seconds = nowSeconds() - t0;
  return res;
}

CrossingEditResult flipSeparatingCrossings(const Design& d, const DesignEditInputs& in, Progress* progress,
                                           int maxFlips) {
  const double t0 = nowSeconds();
  if (progress) progress->report("flip", -1, "rebuilding the simulation");
  Rebuilt r = rebuild(d, in);
  sim::WeaveModel& m = *r.model;
  inverse::FlipOptions fo;
  fo.fixedDofs = r.fixedDofs;
  fo.maxFlips = maxFlips;
  inverse::FlipResult fr = inverse::runFlipping(m, fo, progress);
  CrossingEditResult res;
  res.converged = fr.stage.converged;
  res.status = fr.stage.status;
  res.newtonIterations = fr.stage.iterations;
  res.gradientNorm = m.gradientX().norm();
  m.updateSourceFrames();
  capture(res, d, m, in);
  res.seconds = nowSeconds() - t0;
  return res;
}

}  // namespace weft
