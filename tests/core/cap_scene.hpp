// The woven cap the inverse-design suites share (test_inverse.cpp, test_stage3.cpp): a 3 x 3-cell
// grid graph lifted onto the unit sphere (nodes on the sphere), the unit icosphere as the target,
// width a third of the grid spacing, thickness 0.07 x width, crossings attracted to their nodes.
#pragma once
#include <catch2/catch.hpp>
#include <filesystem>
#include <memory>
#include <random>
#include <vector>

#include "fixtures.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

namespace weft::test {

inline WeaveGraph capGraph() {
  WeaveGraph g = planarGridGraph(3, 0.35);
  for (auto& p : g.nodes) p = Eigen::Vector3d(p.x() - 0.525, p.y() - 0.525, 1.0).normalized();
  validateAndMergeGraph(g, "cap");
  return g;
}

inline RibbonNetwork capNetwork() { return RibbonNetwork::build(capGraph()); }

// The cap as pipeline inputs: dir/graph.obj and dir/target.obj (the icosphere).
inline void writeCapInputs(const std::filesystem::path& dir) {
  writeGraphObj(capGraph(), (dir / "graph.obj").string());
  writeSurfaceObj(makeIcosphere(4), (dir / "target.obj").string());
}

struct CapScene {
  RibbonNetwork net = capNetwork();
  std::shared_ptr<SurfaceQuery> surface = std::make_shared<SurfaceQuery>(makeIcosphere(4));
  std::vector<Eigen::Vector3d> targets;
  std::unique_ptr<sim::WeaveModel> model;
  explicit CapScene(int resolution, double attraction = 1.0) {
    sim::WeaveMaterial mat;
    mat.width = 0.35 / 3;
    mat.thickness = 0.07 * mat.width;
    model = std::make_unique<sim::WeaveModel>(net, resolution, mat);
    sim::AttractionSettings att;
    att.weight = attraction;
    model->setTarget(surface, att);
    for (auto& c : net.crossings()) targets.push_back(net.graph().nodes[c.node]);
    model->setCrossingTargets(targets);
  }
};

// Equilibrium to |g| 1e-11 (a line search that stalls at |g| ~ 1e-9 has reached the precision of
// the energy itself, accepted below 1e-8); returns the gradient norm.
inline double tightEquilibrium(sim::WeaveModel& m) {
  sim::EquilibriumOptions eo;
  eo.gradientTolerance = 1e-11;
  eo.maxIterations = 100;
  auto r = sim::solveEquilibrium(m, eo);
  INFO("equilibrium: " << r.status << ", |g| " << r.gradientNorm << " after " << r.iterations);
  REQUIRE((r.converged || r.gradientNorm < 1e-8));
  return r.gradientNorm;
}

// A random design around the cap's straight state (rest curvatures + kappaScale N(0,1), rest
// lengths x (1 + 0.02 N(0,1))), set on the model and brought to a tight equilibrium; returns it.
inline Eigen::VectorXd perturbedCapDesign(CapScene& sc, unsigned seed, double kappaScale = 0.02) {
  sim::WeaveModel& m = *sc.model;
  std::mt19937 rng(seed);
  std::normal_distribution<double> N01;
  Eigen::VectorXd p = m.getDesign();
  for (int s = 0; s < m.numSegments(); ++s) {
    for (int i = 1; i <= m.resolution() - 1; ++i) p[m.restKappaIndex(s, i)] += kappaScale * N01(rng);
    p[m.restLengthIndex(s)] *= 1.0 + 0.02 * N01(rng);
  }
  m.setDesign(p);
  tightEquilibrium(m);
  return p;
}

// Stage I on the cap from the surface-projected design (rest-length weight 0.1, smoothing 10, as
// the simulation-core issue's figures), then the equilibrium at attraction 1e-5.
inline inverse::StageResult runCapStage1(CapScene& sc) {
  sim::WeaveModel& m = *sc.model;
  inverse::initializeDesignFromSurface(m, *sc.surface);
  m.setAttractionWeight(1e-5);
  inverse::Stage1Options s1;
  s1.restLengthWeight = 0.1;
  s1.smoothingWeight = 10;
  inverse::StageResult r = inverse::runStage1(m, s1, {}, nullptr);
  sim::solveEquilibrium(m, {});
  return r;
}

// A unit vector of n independent N(0,1) draws.
inline Eigen::VectorXd randomUnitDirection(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N01;
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) d[i] = N01(rng);
  return d / d.norm();
}

}  // namespace weft::test
