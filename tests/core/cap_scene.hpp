// The woven cap the inverse-design suites share (test_inverse.cpp, test_stage3.cpp): a 3 x 3-cell
// grid graph lifted onto the unit sphere (nodes on the sphere), the unit icosphere as the target,
// width a third of the grid spacing, thickness 0.07 x width, crossings attracted to their nodes.
#pragma once
#include <catch2/catch.hpp>
#include <memory>
#include <vector>

#include "fixtures.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

namespace weft::test {

inline RibbonNetwork capNetwork() {
  WeaveGraph g = planarGridGraph(3, 0.35);
  for (auto& p : g.nodes) p = Eigen::Vector3d(p.x() - 0.525, p.y() - 0.525, 1.0).normalized();
  validateAndMergeGraph(g, "cap");
  return RibbonNetwork::build(g);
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

}  // namespace weft::test
