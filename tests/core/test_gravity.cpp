// Tests of the self-weight load (weft/analysis/gravity.hpp): the load's potential and gradient
// (central differences, total weight), a horizontal cantilever strip against Euler-Bernoulli's
// tip deflection q L^4 / (8 E I), and the support selection.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/test_sim_fd.hpp"
#include "weft/analysis/gravity.hpp"
#include "weft/errors.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/weave_model.hpp"

namespace {

using weft::analysis::gravityForce;
using weft::analysis::lumpedVolume;

// Ribbon A: one segment along x from the crossing at the origin (clamped: all 9 joint DoFs fixed)
// to a free end at (length, 0, 0); ribbon B a short stub pair across the crossing.
struct Cantilever {
  double length = 1.0, width = 0.05, thickness = 0.002;
  int resolution;
  std::unique_ptr<weft::sim::WeaveModel> model;
  std::vector<int> fixed;
  int segA = -1;
  explicit Cantilever(int n) : resolution(n) {
    weft::WeaveGraph g;
    g.nodes = {{0, 0, 0}, {length, 0, 0}, {0, -0.1, 0}, {0, 0.1, 0}};
    g.edges = {{{0, 1}}, {{2, 0}}, {{0, 3}}};
    weft::validateAndMergeGraph(g, "cantilever");
    weft::RibbonNetwork net = weft::RibbonNetwork::build(g, "cantilever");
    for (auto& c : net.crossings()) c.type = weft::CrossingType::Passthrough;
    weft::sim::WeaveMaterial mat;
    mat.width = width;
    mat.thickness = thickness;
    model = std::make_unique<weft::sim::WeaveModel>(net, resolution, mat);
    for (int k = 0; k < 9; ++k) fixed.push_back(model->crossingDofOffset(0) + k);
    for (int s = 0; s < model->numSegments(); ++s)
      if (std::abs((model->segmentPoints(s).back() - model->segmentPoints(s).front()).x()) > 0.5 * length) segA = s;
  }
};

}  // namespace

TEST_CASE("self-weight load: potential, gradient and total weight", "[analysis][gravity]") {
  const auto net = weft::RibbonNetwork::build(weft::test::gridGraph(4, 3), "grid");
  weft::sim::WeaveModel model(net, 6, weft::test::material(0.08));
  const Eigen::Vector3d up(0.2, 1, -0.3);
  const double c = 3.5;
  const Eigen::VectorXd f = gravityForce(model, c, up);
  REQUIRE(f.norm() > 0);
  // total weight: the lumped volumes add up to the rods' volume (shared terminal edges once)
  const Eigen::VectorXd vol = lumpedVolume(model);
  double expected = 0;
  for (int s = 0; s < model.numSegments(); ++s) {
    const auto rl = model.segmentRestLengths(s);
    const auto w = model.edgeWidths(s);
    for (int j = 0; j < model.resolution(); ++j) expected += std::abs(rl[j]) * w[j] * model.material().thickness;
  }
  double sharedEdges = 0;  // counted in both segments above: subtract one copy
  for (const auto& cr : net.crossings())
    for (int X = 0; X < 2; ++X)
      if (cr.incoming[X] >= 0 && cr.outgoing[X] >= 0) {
        const int s = cr.outgoing[X];
        sharedEdges += std::abs(model.segmentRestLengths(s)[0]) * model.edgeWidths(s)[0] * model.material().thickness;
      }
  expected -= sharedEdges;
  double lumped = 0;
  for (int s = 0; s < model.numSegments(); ++s)
    for (int v = 0; v <= model.resolution(); ++v)
      if (model.vertexDof(s, v) >= 0) lumped += vol[model.vertexDof(s, v)];
  for (int k = 0; k < model.numCrossings(); ++k) lumped += vol[model.crossingDofOffset(k)];
  CHECK(lumped == Approx(expected).epsilon(1e-12));
  // V(x) = f . x: central differences of the energy with the load give the gradient g + f, and
  // lifting the whole weave by h raises V by c x volume x h
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0, 1);
  Eigen::VectorXd u(model.numSimDofs());
  for (int i = 0; i < u.size(); ++i) u[i] = N(rng);
  const Eigen::VectorXd x0 = model.getDoFs();
  auto energy = [&](double h) {
    model.setDoFs(x0 + h * u);
    return weft::test::scalarVec(model.energy() + f.dot(model.getDoFs()));
  };
  model.setDoFs(x0);
  const double analytic = (model.gradientX() + f).dot(u);
  const auto r = weft::test::fdCheck(energy, weft::test::scalarVec(analytic), 1e-3);
  INFO(r.describe());
  CHECK(r.bestError < 1e-6);
  CHECK(r.secondOrder);
  Eigen::VectorXd lift = Eigen::VectorXd::Zero(model.numSimDofs());
  for (int s = 0; s < model.numSegments(); ++s)
    for (int v = 0; v <= model.resolution(); ++v)
      if (model.vertexDof(s, v) >= 0) lift.segment<3>(model.vertexDof(s, v)) = up.normalized();
  for (int k = 0; k < model.numCrossings(); ++k) lift.segment<3>(model.crossingDofOffset(k)) = up.normalized();
  CHECK(f.dot(lift) == Approx(c * expected).epsilon(1e-12));
  model.setDoFs(x0);
}

TEST_CASE("a horizontal cantilever strip sags as Euler-Bernoulli predicts", "[analysis][gravity]") {
  Cantilever cb(40);
  REQUIRE(cb.segA >= 0);
  weft::sim::WeaveModel& m = *cb.model;
  const double E = m.material().youngModulus, w = cb.width, t = cb.thickness;
  const double I = w * t * t * t / 12, A = w * t;
  // the clamp holds the terminal edge (vertices 0 and 1, centred on the crossing); the discrete
  // bending at vertex 1 acts over its Voronoi region, which reaches back to the crossing centre,
  // so the discrete cantilever is clamped there: L = tip - crossing centre
  const double L = (m.segmentPoints(cb.segA).back() - m.crossingPosition(0)).norm();
  const double target = 1e-3 * L;  // small deflection: the linear theory's regime
  const double c = target * 8 * E * I / (A * std::pow(L, 4));
  const Eigen::VectorXd f = gravityForce(m, c, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d tip0 = m.segmentPoints(cb.segA).back();
  weft::analysis::LoadedSolveOptions lo;
  lo.fixedVariables = cb.fixed;
  auto r = weft::analysis::solveLoadedEquilibrium(m, f, lo);
  INFO(r.status << ", |g| " << r.gradientNorm << " / |f| " << r.loadNorm << " after " << r.iterations);
  REQUIRE(r.converged);
  const Eigen::Vector3d tip = m.segmentPoints(cb.segA).back();
  const double sag = tip0.z() - tip.z();
  const double qL4 = c * A * std::pow(L, 4) / (8 * E * I);
  INFO("tip sag " << sag << " vs Euler-Bernoulli " << qL4 << ": error " << 100 * (sag / qL4 - 1) << " %");
  CHECK(std::abs(sag / qL4 - 1) < 0.02);
  CHECK(std::abs(tip.y() - tip0.y()) < 1e-3 * sag);
}

TEST_CASE("supports: bottom, top and listed crossings", "[analysis][gravity]") {
  const auto net = weft::RibbonNetwork::build(weft::test::gridGraph(4, 3), "grid");
  weft::sim::WeaveModel model(net, 6, weft::test::material(0.08));
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const auto bottom = weft::analysis::supportCrossings(model, "bottom", up);
  const auto top = weft::analysis::supportCrossings(model, "top", up);
  REQUIRE(!bottom.empty());
  REQUIRE(!top.empty());
  for (int c : bottom) CHECK(model.crossingPosition(c).y() < 0.1);
  for (int c : top) CHECK(model.crossingPosition(c).y() > 0.5);
  CHECK(weft::analysis::supportCrossings(model, "ids:2,0,2", up) == std::vector<int>{0, 2});
  CHECK_THROWS_AS(weft::analysis::supportCrossings(model, "ids:99", up), weft::InputError);
  CHECK_THROWS_AS(weft::analysis::supportCrossings(model, "left", up), weft::InputError);
  CHECK(weft::analysis::crossingPositionDofs(model, {1}).size() == 3);
}
