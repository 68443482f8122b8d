// Tests of the whole-weave model (weft/sim/weave_model.hpp) and the Newton solver: DoF counts,
// central-difference gradients and Hessian blocks (x, p and mixed) at random states of small
// in-code networks (a biaxial grid with valence 2/3/4 crossings, a closed torus grid of rings)
// and of sphere_1 at resolution 5, rigid-motion invariance, and equilibrium solves.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "core/test_sim_fd.hpp"
#include "test_support.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

using weft::test::fdCheck;
using weft::test::scalarVec;
using weft::test::gridGraph;
using weft::test::material;
using weft::test::torusGraph;

namespace {


void perturb(weft::sim::WeaveModel& model, std::mt19937& rng, double amp) {
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd x = model.getDoFs();
  for (int i = 0; i < x.size(); ++i) x[i] += amp * U(rng);
  for (int c = 0; c < model.numCrossings(); ++c) {
    const int o = model.crossingDofOffset(c);
    for (int d = 3; d < 6; ++d) x[o + d] += 2 * amp * U(rng);  // omega != 0
    x[o + 7] = model.getDoFs()[o + 7] * (1 + 0.2 * U(rng));
    x[o + 8] = model.getDoFs()[o + 8] * (1 + 0.2 * U(rng));
  }
  model.setDoFs(x);
  Eigen::VectorXd p = model.getDesign();
  for (int s = 0; s < model.numSegments(); ++s) {
    for (int i = 1; i < model.resolution(); ++i) p[model.restKappaIndex(s, i)] += 0.1 * U(rng);
    p[model.restLengthIndex(s)] *= 1 + 0.05 * U(rng);
  }
  model.setDesign(p);
}

Eigen::VectorXd randomVec(int n, std::mt19937& rng) {
  std::normal_distribution<double> N(0, 1);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = N(rng);
  return v;
}

// Checks every derivative of the model at its current state along random directions.
void checkModelDerivatives(weft::sim::WeaveModel& model, std::mt19937& rng, double hx = 1e-3) {
  const Eigen::VectorXd x0 = model.getDoFs(), p0 = model.getDesign();
  Eigen::VectorXd gx, gp;
  model.gradient(gx, &gp);
  REQUIRE(gx.norm() > 1e-8);
  REQUIRE(gp.norm() > 1e-8);
  Eigen::VectorXd gx2;
  model.gradient(gx2);
  CHECK((gx2 - gx).norm() <= 1e-12 * gx.norm());
  weft::sim::HessianBlocks B;
  model.hessian(B);
  Eigen::SparseMatrix<double> Hxx;
  model.hessianXX(Hxx);
  CHECK((Eigen::MatrixXd(Hxx) - Eigen::MatrixXd(B.xx)).norm() <= 1e-12 * Eigen::MatrixXd(B.xx).norm());
  const Eigen::VectorXd ux = randomVec(model.numSimDofs(), rng), up = randomVec(model.numDesignDofs(), rng);
  auto atX = [&](double h) {
    model.setDoFs(x0 + h * ux);
    model.setDesign(p0);
  };
  auto atP = [&](double h) {
    model.setDoFs(x0);
    model.setDesign(p0 + h * up);
  };
  auto energyX = [&](double h) {
    atX(h);
    return scalarVec(model.energy());
  };
  auto energyP = [&](double h) {
    atP(h);
    return scalarVec(model.energy());
  };
  auto gradXalongX = [&](double h) {
    atX(h);
    return model.gradientX();
  };
  auto gradPalongX = [&](double h) {
    atX(h);
    return model.gradientP();
  };
  auto gradXalongP = [&](double h) {
    atP(h);
    return model.gradientX();
  };
  auto gradPalongP = [&](double h) {
    atP(h);
    return model.gradientP();
  };
  const Eigen::VectorXd Hxx_u = B.xx.selfadjointView<Eigen::Upper>() * ux;
  const Eigen::VectorXd Hpp_u = B.pp.selfadjointView<Eigen::Upper>() * up;
  const Eigen::VectorXd Hxp_u = B.xp * up;
  const Eigen::VectorXd Hpx_u = B.xp.transpose() * ux;
  struct Case {
    const char* name;
    std::function<Eigen::VectorXd(double)> f;
    Eigen::VectorXd analytic;
    double h0;
  };
  std::vector<Case> cases{{"dE/dx", energyX, scalarVec(gx.dot(ux)), hx},
                          {"dE/dp", energyP, scalarVec(gp.dot(up)), 1e-3},
                          {"Hxx", gradXalongX, Hxx_u, hx},
                          {"Hpx", gradPalongX, Hpx_u, hx},
                          {"Hxp", gradXalongP, Hxp_u, 1e-3},
                          {"Hpp", gradPalongP, Hpp_u, 1e-3}};
  for (auto& c : cases) {
    REQUIRE(c.analytic.norm() > 0);
    const auto r = fdCheck(c.f, c.analytic, c.h0);
    INFO(c.name << ": " << r.describe());
    CHECK(r.bestError < 1e-6);
    CHECK(r.secondOrder);
  }
  model.setDoFs(x0);
  model.setDesign(p0);
}
}  // namespace

TEST_CASE("weave model DoF counts match the network formulas", "[sim][model]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 3), "grid");
  for (int n : {5, 8, 20}) {
    weft::sim::WeaveModel model(net, n, material(0.08));
    CHECK(model.numSimDofs() == net.simDofs(n));
    CHECK(model.numDesignDofs() == net.designDofs(n));
  }
}

TEST_CASE("weave model derivatives on a biaxial grid match central differences", "[sim][model]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 3), "grid");
  weft::sim::WeaveModel model(net, 6, material(0.08));
  // a target plane below the grid for the surface term
  weft::TriangleMesh plane;
  plane.V.resize(4, 3);
  plane.V << -1, -1, -0.2, 2, -1, -0.1, 2, 2, -0.2, -1, 2, -0.3;
  plane.F.resize(2, 3);
  plane.F << 0, 1, 2, 0, 2, 3;
  weft::sim::AttractionSettings att;
  att.weight = 100;
  model.setTarget(std::make_shared<weft::SurfaceQuery>(plane), att);
  std::mt19937 rng(3);
  perturb(model, rng, 0.01);
  SECTION("away from the source frames") { checkModelDerivatives(model, rng); }
  SECTION("after a source-frame update") {
    model.updateSourceFrames();
    checkModelDerivatives(model, rng);
  }
  SECTION("with live closest points") {
    att.holdClosestPointsFixed = false;
    model.setTarget(std::make_shared<weft::SurfaceQuery>(plane), att);
    checkModelDerivatives(model, rng);
  }
}

TEST_CASE("weave model derivatives on closed torus rings match central differences", "[sim][model]") {
  const auto net = weft::RibbonNetwork::build(torusGraph(6, 4), "torus");
  weft::sim::WeaveModel model(net, 5, material(0.15));
  weft::sim::AttractionSettings att;
  att.weight = 10;
  model.setAttraction(att);
  std::mt19937 rng(5);
  perturb(model, rng, 0.01);
  checkModelDerivatives(model, rng);
}

TEST_CASE("sphere_1 at resolution 5: derivatives match central differences", "[sim][model][reference]") {
  WEFT_REQUIRE_REFERENCE(dir);
  const auto graph = weft::readGraphObj((dir / "sphere_1" / "graph.obj").string());
  const auto net = weft::RibbonNetwork::build(graph, "sphere_1");
  weft::sim::WeaveModel big(net, 20, material(0.117801));
  CHECK(big.numSimDofs() == 13230);
  CHECK(big.numDesignDofs() == 3600);
  weft::sim::WeaveModel model(net, 5, material(0.117801));
  const auto surf = weft::readSurfaceObj((dir / "sphere_1" / "surface.obj").string());
  weft::sim::AttractionSettings att;
  model.setTarget(std::make_shared<weft::SurfaceQuery>(surf), att);
  std::mt19937 rng(9);
  perturb(model, rng, 0.005);
  checkModelDerivatives(model, rng);
}

TEST_CASE("elastic gradient is orthogonal to rigid motions", "[sim][model]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 4), "grid");
  weft::sim::WeaveModel model(net, 6, material(0.08));
  std::mt19937 rng(13);
  perturb(model, rng, 0.01);
  model.updateSourceFrames();
  const Eigen::VectorXd g = model.gradientX();  // no attraction set: elastic only
  REQUIRE(g.norm() > 1e-6);
  for (int axis = 0; axis < 6; ++axis) {
    const Eigen::Vector3d a = Eigen::Vector3d::Unit(axis % 3);
    const bool rot = axis >= 3;
    Eigen::VectorXd d = Eigen::VectorXd::Zero(model.numSimDofs());
    for (int s = 0; s < model.numSegments(); ++s) {
      const auto& P = model.segmentPoints(s);
      for (int v = 0; v <= model.resolution(); ++v)
        if (model.vertexDof(s, v) >= 0) d.segment<3>(model.vertexDof(s, v)) = rot ? Eigen::Vector3d(a.cross(P[v])) : a;
      for (int j = 0; j < model.resolution(); ++j)
        if (model.thetaDof(s, j) >= 0 && rot) d[model.thetaDof(s, j)] = a.dot((P[j + 1] - P[j]).normalized());
    }
    for (int c = 0; c < model.numCrossings(); ++c) {
      const int o = model.crossingDofOffset(c);
      d.segment<3>(o) = rot ? Eigen::Vector3d(a.cross(model.crossingPosition(c))) : a;
      if (rot) d.segment<3>(o + 3) = a;
    }
    INFO("axis " << axis);
    CHECK(std::abs(g.dot(d)) <= 1e-9 * g.norm() * d.norm());
  }
}

TEST_CASE("Newton equilibrium converges on a grid, CHOLMOD, LDLT and supernodal LLT agree", "[sim][equilibrium]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 4), "grid");
  double energies[3];
  int k = 0;
  for (auto kind : {weft::sim::LinearSolverKind::Cholmod, weft::sim::LinearSolverKind::SimplicialLDLT,
                    weft::sim::LinearSolverKind::Supernodal}) {
    weft::sim::WeaveModel model(net, 8, material(0.08));
    weft::sim::AttractionSettings att;
    att.weight = 100;
    model.setAttraction(att);
    const double E0 = model.energy();
    weft::sim::EquilibriumOptions opt;
    opt.solver = kind;
    const auto res = weft::sim::solveEquilibrium(model, opt);
    INFO(res.status << " after " << res.iterations << " iterations, |g| = " << res.gradientNorm);
    CHECK(res.converged);
    CHECK(res.gradientNorm < 1e-8);
    CHECK(res.energy < E0);
    CHECK(model.getDoFs().allFinite());
    CHECK(model.gradientX().norm() < 1e-7);
    REQUIRE(!res.history.empty());
    CHECK(res.history.back().gradientNorm == Approx(res.gradientNorm));
    energies[k++] = res.energy;
  }
  CHECK(energies[0] == Approx(energies[1]).epsilon(1e-8));
  CHECK(energies[0] == Approx(energies[2]).epsilon(1e-8));
}

TEST_CASE("Newton reports an honest failure when the iteration budget is too small", "[sim][equilibrium]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(3, 3), "grid");
  weft::sim::WeaveModel model(net, 8, material(0.08));
  weft::sim::AttractionSettings att;
  att.weight = 100;
  model.setAttraction(att);
  weft::sim::EquilibriumOptions opt;
  opt.maxIterations = 1;
  const auto res = weft::sim::solveEquilibrium(model, opt);
  CHECK_FALSE(res.converged);
  CHECK(res.status == "iteration limit");
  CHECK(model.getDoFs().allFinite());
}

TEST_CASE("ribbon extraction: rest shape in ribbon order, geometry and crossings", "[sim][model]") {
  for (int closedCase = 0; closedCase < 2; ++closedCase) {
    const auto net = weft::RibbonNetwork::build(closedCase ? torusGraph(6, 4) : gridGraph(4, 3), "net");
    const int n = 6;
    weft::sim::WeaveModel model(net, n, material(0.08));
    std::mt19937 rng(21);
    perturb(model, rng, 0.005);
    const auto ribbons = model.extractRibbons();
    REQUIRE(ribbons.size() == net.ribbons().size());
    for (size_t r = 0; r < ribbons.size(); ++r) {
      const auto& d = ribbons[r];
      const auto& rb = net.ribbons()[r];
      CHECK(d.closed == rb.closed);
      CHECK(d.label == "R" + std::to_string(r + 1));
      const size_t edges = rb.segments.size() * (n - 1) + (rb.closed ? 0 : 1);
      REQUIRE(d.restLengths.size() == edges);
      CHECK(d.turningAngles.size() == edges);
      CHECK(d.widths.size() == edges);
      CHECK(d.normals.size() == edges);
      CHECK(d.points.size() == edges + (rb.closed ? 0 : 1));
      // closed: the rest lengths add up to the sum of the segments' rest lengths
      double total = 0, sumL = 0;
      for (double l : d.restLengths) total += l;
      for (int s : rb.segments) sumL += model.getDesign()[model.restLengthIndex(s)];
      if (rb.closed) CHECK(total == Approx(sumL).epsilon(1e-12));
      // turning angles are 2 atan(kappaBar / 2) of the rod vertices, in order
      const int s0 = rb.segments[0];
      const size_t first = rb.closed ? 0 : 1;
      CHECK(d.turningAngles[first] == Approx(2 * std::atan(0.5 * model.getDesign()[model.restKappaIndex(s0, 1)])));
      if (!rb.closed) CHECK(d.turningAngles[0] == 0.0);
      for (const auto& nrm : d.normals) CHECK(nrm.norm() == Approx(1.0).epsilon(1e-12));
      for (const auto& c : d.crossings) {
        REQUIRE(c.edge >= 0);
        REQUIRE(c.edge < int(edges));
        // the crossing sits at the midpoint of its edge, offset by thickness/2 along the normal
        const Eigen::Vector3d mid = 0.5 * (d.points[c.edge] + d.points[(c.edge + 1) % d.points.size()]);
        const double off = (mid - model.crossingPosition(c.crossing)).norm();
        CHECK(off == Approx(0.5 * model.material().thickness).epsilon(1e-9));
      }
    }
  }
}

TEST_CASE("density-based widths stay in the requested range and change the stiffness", "[sim][model]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(5, 4), "grid");
  weft::sim::WeaveModel model(net, 6, material(0.08));
  const double E0 = [&] {
    std::mt19937 rng(1);
    weft::sim::WeaveModel m2 = model;
    perturb(m2, rng, 0.01);
    return m2.elasticEnergy();
  }();
  weft::sim::applyDensityBasedWidths(model, 0.5, 1.5);
  double lo = 1e9, hi = 0;
  for (int s = 0; s < model.numSegments(); ++s)
    for (double w : model.edgeWidths(s)) {
      lo = std::min(lo, w);
      hi = std::max(hi, w);
    }
  CHECK(lo >= 0.5 * 0.08 - 1e-12);
  CHECK(hi <= 1.5 * 0.08 + 1e-12);
  CHECK(hi > lo);
  std::mt19937 rng(1);
  perturb(model, rng, 0.01);
  CHECK(model.elasticEnergy() != Approx(E0));
}

TEST_CASE("assembly plan and results do not depend on the thread count", "[sim][model]") {
  // buildAssembly's per-segment passes and the assembly itself run in parallel over segments:
  // fresh models (each builds its own plan) at 1 and 2 threads give the same pattern and values
  const auto net = weft::RibbonNetwork::build(gridGraph(5, 4), "grid");
  Eigen::VectorXd g[2], gd[2];
  Eigen::SparseMatrix<double> H[2], Hf[2];
  for (int k = 0; k < 2; ++k) {
    weft::sim::WeaveModel model(net, 6, material(0.08));
    model.setThreads(k + 1);
    std::mt19937 r2(11);
    perturb(model, r2, 0.01);
    model.derivativesXX(g[k], H[k]);
    model.hessianFull(Hf[k]);
    Eigen::VectorXd gp;
    model.gradient(gd[k], &gp);
  }
  REQUIRE(g[0].norm() > 1e-8);
  REQUIRE(H[0].nonZeros() > 0);
  CHECK(H[0].nonZeros() == H[1].nonZeros());
  CHECK(Hf[0].nonZeros() == Hf[1].nonZeros());
  CHECK(std::equal(H[0].innerIndexPtr(), H[0].innerIndexPtr() + H[0].nonZeros(), H[1].innerIndexPtr()));
  CHECK(std::equal(H[0].outerIndexPtr(), H[0].outerIndexPtr() + H[0].cols() + 1, H[1].outerIndexPtr()));
  CHECK(std::equal(H[0].valuePtr(), H[0].valuePtr() + H[0].nonZeros(), H[1].valuePtr()));
  CHECK(std::equal(Hf[0].valuePtr(), Hf[0].valuePtr() + Hf[0].nonZeros(), Hf[1].valuePtr()));
  CHECK(g[0] == g[1]);
  CHECK(gd[0] == gd[1]);
}

TEST_CASE("Newton reuses the previous solve's analysis for the same pattern, same results", "[sim][equilibrium]") {
  // EquilibriumOptions::reuseAnalysis: a second solve on the same topology takes the analysed
  // solver of the first (thread-local); its Newton history must equal a fresh analysis bit for bit,
  // and a solve on another pattern in between must not pick it up
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 4), "grid");
  const auto other = weft::RibbonNetwork::build(gridGraph(3, 5), "grid2");
  weft::sim::AttractionSettings att;
  att.weight = 100;
  auto solveFresh = [&](const weft::RibbonNetwork& nw, bool reuse) {
    weft::sim::WeaveModel model(nw, 8, material(0.08));
    model.setAttraction(att);
    weft::sim::EquilibriumOptions opt;
    opt.reuseAnalysis = reuse;
    return weft::sim::solveEquilibrium(model, opt);
  };
  const auto ref = solveFresh(net, false);
  REQUIRE(ref.converged);
  CHECK_FALSE(ref.analysisReused);
  const auto first = solveFresh(net, true);  // nothing cached by the reuse = false solve
  CHECK_FALSE(first.analysisReused);
  const auto second = solveFresh(net, true);  // same pattern: reused
  CHECK(second.analysisReused);
  const auto third = solveFresh(other, true);  // other pattern: analysed afresh
  CHECK_FALSE(third.analysisReused);
  CHECK(third.converged);
  const auto fourth = solveFresh(other, true);
  CHECK(fourth.analysisReused);
  CHECK(fourth.energy == third.energy);
  for (const auto* r : {&first, &second}) {
    REQUIRE(r->history.size() == ref.history.size());
    for (size_t i = 0; i < ref.history.size(); ++i) {
      CHECK(r->history[i].energy == ref.history[i].energy);
      CHECK(r->history[i].gradientNorm == ref.history[i].gradientNorm);
      CHECK(r->history[i].shift == ref.history[i].shift);
    }
    CHECK(r->factorizations == ref.factorizations);
  }
}
