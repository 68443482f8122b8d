// Tests of the crossing forces of a WeaveModel (WeaveModel::crossingForces; reference-notes §8.1,
// the authors' rivetForces with skipBRods): per crossing J and label X, force = -dE_X/dpos_J and
// torque = -dE_X/domega_J (omega = 0), E_X the elastic energy of the segments whose end at J is
// labelled X. Checked: A part + B part = the full elastic joint gradient; central differences of
// E_X (sum of per-segment energies) in the crossing position and rotation; f_A = -f_B at an
// elastic equilibrium without attraction; covariance under a rigid motion of the whole state;
// the state is left unchanged when the source frames are stale.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "core/test_sim_fd.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"

using weft::test::fdCheck;
using weft::test::perturbDesign;
using weft::test::perturbState;
using weft::test::scalarVec;
using weft::test::gridGraph;
using weft::test::material;
using weft::test::torusGraph;
using CF = weft::sim::WeaveModel::CrossingForce;

namespace {



double maxForce(const std::vector<CF>& f) {
  double m = 0;
  for (const auto& c : f) m = std::max(m, c.force.norm());
  return m;
}

// E_X at crossing c: the energies of the segments whose end at c is labelled X.
double labelEnergy(const weft::sim::WeaveModel& model, int c, int label) {
  const auto& segs = model.network().segments();
  double E = 0;
  for (int s = 0; s < model.numSegments(); ++s) {
    const bool a = segs[s].startCrossing == c && segs[s].startLabel == label;
    const bool b = segs[s].endCrossing == c && segs[s].endLabel == label;
    if (a || b) E += model.segmentElasticEnergy(s);
  }
  return E;
}
}  // namespace

TEST_CASE("crossing forces: the A and B parts add up to the elastic joint gradient", "[sim][forces]") {
  for (int torus = 0; torus < 2; ++torus) {
    const auto net = weft::RibbonNetwork::build(torus ? torusGraph(6, 4) : gridGraph(4, 3), "net");
    weft::sim::WeaveModel model(net, torus ? 5 : 6, material(torus ? 0.15 : 0.08));
    std::mt19937 rng(31 + torus);
    perturbDesign(model, rng, 0.2);
    perturbState(model, rng, 0.01);
    model.updateSourceFrames();
    const Eigen::VectorXd g = model.gradientX();  // no attraction set: elastic only
    const auto fA = model.crossingForces(weft::kLabelA);
    const auto fB = model.crossingForces(weft::kLabelB);
    REQUIRE(int(fA.size()) == model.numCrossings());
    const double scale = std::max(maxForce(fA), maxForce(fB));
    REQUIRE(scale > 1e-4);
    double maxTorque = 0;
    for (int c = 0; c < model.numCrossings(); ++c) {
      INFO("torus " << torus << " crossing " << c);
      const int o = model.crossingDofOffset(c);
      CHECK((fA[c].force + fB[c].force + g.segment<3>(o)).norm() <= 1e-10 * scale);
      CHECK((fA[c].torque + fB[c].torque + g.segment<3>(o + 3)).norm() <= 1e-10 * scale);
      maxTorque = std::max(maxTorque, fA[c].torque.norm());
      // decomposition
      const auto type = net.crossings()[c].type;
      const double sA = type == weft::CrossingType::AOverB ? 1.0 : -1.0;
      const Eigen::Vector3d n = model.crossingNormal(c);
      CHECK(fA[c].normal == Approx(sA * n.dot(fA[c].force)).margin(1e-14 * scale));
      CHECK(fB[c].normal == Approx(-sA * n.dot(fB[c].force)).margin(1e-14 * scale));
      for (const CF* f : {&fA[c], &fB[c]}) {
        CHECK(f->tangential >= 0);
        CHECK(f->normal * f->normal + f->tangential * f->tangential ==
              Approx(f->force.squaredNorm()).margin(1e-12 * scale * scale));
      }
    }
    CHECK(maxTorque > 1e-6);
  }
}

TEST_CASE("crossing force and torque are minus the derivatives of E_A (and E_B)", "[sim][forces]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 3), "grid");
  weft::sim::WeaveModel model(net, 6, material(0.08));
  std::mt19937 rng(7);
  perturbDesign(model, rng, 0.2);
  perturbState(model, rng, 0.01);
  model.updateSourceFrames();
  const Eigen::VectorXd x0 = model.getDoFs();
  std::uniform_real_distribution<double> U(-1, 1);
  for (int label : {weft::kLabelA, weft::kLabelB}) {
    model.setDoFs(x0);  // the difference quotients below leave the model at the last trial point
    const auto F = model.crossingForces(label);
    for (int c = 0; c < model.numCrossings(); ++c) {
      const int o = model.crossingDofOffset(c);
      const Eigen::Vector3d u(U(rng), U(rng), U(rng));
      for (int part = 0; part < 2; ++part) {  // 0: position, 1: rotation
        const Eigen::Vector3d gen = part == 0 ? F[c].force : F[c].torque;
        if (gen.norm() == 0) {
          // a label with no segment at this crossing (valence 2/3 ends) contributes nothing
          CHECK(labelEnergy(model, c, label) == 0.0);
          continue;
        }
        auto EX = [&](double h) {
          Eigen::VectorXd x = x0;
          x.segment<3>(o + 3 * part) += h * u;
          model.setDoFs(x);
          return scalarVec(labelEnergy(model, c, label));
        };
        const auto r = fdCheck(EX, scalarVec(-gen.dot(u)), part ? 4e-2 : 1e-3);
        INFO("label " << label << " crossing " << c << (part ? " torque: " : " force: ") << r.describe());
        CHECK(r.bestError < 1e-6);
        CHECK(r.secondOrder);
      }
    }
  }
  model.setDoFs(x0);
}

TEST_CASE("crossing forces at stale source frames re-centre a copy and leave the state alone", "[sim][forces]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 3), "grid");
  weft::sim::WeaveModel model(net, 6, material(0.08));
  std::mt19937 rng(11);
  perturbDesign(model, rng, 0.2);
  perturbState(model, rng, 0.01);  // omega != 0
  const Eigen::VectorXd x0 = model.getDoFs();
  const double E0 = model.elasticEnergy();
  const auto stale = model.crossingForces();
  CHECK(model.getDoFs() == x0);
  model.updateSourceFrames();
  CHECK(model.elasticEnergy() == Approx(E0).epsilon(1e-12));
  const auto fresh = model.crossingForces();
  const double scale = maxForce(fresh);
  REQUIRE(scale > 1e-4);
  for (int c = 0; c < model.numCrossings(); ++c) {
    CHECK((stale[c].force - fresh[c].force).norm() <= 1e-9 * scale);
    CHECK((stale[c].torque - fresh[c].torque).norm() <= 1e-9 * scale);
  }
}

TEST_CASE("at an elastic equilibrium without attraction f_A = -f_B at every free crossing", "[sim][forces]") {
  const auto net = weft::RibbonNetwork::build(gridGraph(4, 4), "grid");
  weft::sim::WeaveModel model(net, 8, material(0.08));
  std::mt19937 rng(17);
  perturbDesign(model, rng, 0.3);  // rest curvatures: a stressed equilibrium
  // hold one interior crossing (removes the rigid motions)
  int held = -1;
  for (int c = 0; c < model.numCrossings() && held < 0; ++c)
    if (net.crossings()[c].valence == 4) held = c;
  REQUIRE(held >= 0);
  weft::sim::EquilibriumOptions opt;
  opt.gradientTolerance = 1e-11;  // |f_A + f_B| <= |g|: well below the bound checked
  for (int d = 0; d < 9; ++d) opt.fixedVariables.push_back(model.crossingDofOffset(held) + d);
  const auto res = weft::sim::solveEquilibrium(model, opt);
  INFO(res.status << " after " << res.iterations << " iterations, |g| = " << res.gradientNorm);
  REQUIRE(res.converged);
  const auto fA = model.crossingForces(weft::kLabelA);
  const auto fB = model.crossingForces(weft::kLabelB);
  const double scale = maxForce(fA);
  REQUIRE(scale > 1e-4);
  int checked = 0;
  for (int c = 0; c < model.numCrossings(); ++c) {
    if (c == held) continue;
    INFO("crossing " << c << " valence " << net.crossings()[c].valence);
    CHECK((fA[c].force + fB[c].force).norm() <= 1e-6 * scale);
    CHECK((fA[c].torque + fB[c].torque).norm() <= 1e-6 * scale);
    // the same separation seen from either ribbon
    CHECK(fA[c].normal == Approx(fB[c].normal).margin(1e-6 * scale));
    CHECK(fA[c].tangential == Approx(fB[c].tangential).margin(1e-6 * scale));
    ++checked;
  }
  CHECK(checked == model.numCrossings() - 1);
}

TEST_CASE("crossing forces are covariant under a rigid motion of the state", "[sim][forces]") {
  const auto net = weft::RibbonNetwork::build(torusGraph(6, 4), "torus");
  weft::sim::WeaveModel model(net, 5, material(0.15));
  std::mt19937 rng(23);
  perturbDesign(model, rng, 0.2);
  perturbState(model, rng, 0.01);
  model.updateSourceFrames();
  const auto f0 = model.crossingForces();
  const double scale = maxForce(f0);
  REQUIRE(scale > 1e-4);

  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(0.3, -1.1, 2.0);
  const int n = model.resolution();
  // source frames: per segment n (tangent, director) pairs, n+1 twists, 2 terminal angles; per
  // crossing (bisector, normal)
  std::vector<double> fr = model.sourceFrames();
  size_t k = 0;
  auto rot = [&](size_t at) {
    const Eigen::Vector3d v = Q * Eigen::Vector3d(fr[at], fr[at + 1], fr[at + 2]);
    for (int d = 0; d < 3; ++d) fr[at + d] = v[d];
  };
  for (int s = 0; s < model.numSegments(); ++s) {
    for (int j = 0; j < 2 * n; ++j, k += 3) rot(k);
    k += (n + 1) + 2;
  }
  for (int c = 0; c < model.numCrossings(); ++c)
    for (int j = 0; j < 2; ++j, k += 3) rot(k);
  REQUIRE(k == fr.size());
  Eigen::VectorXd x = model.getDoFs();
  for (int s = 0; s < model.numSegments(); ++s)
    for (int v = 0; v <= n; ++v)
      if (model.vertexDof(s, v) >= 0) x.segment<3>(model.vertexDof(s, v)) = Q * x.segment<3>(model.vertexDof(s, v)) + shift;
  for (int c = 0; c < model.numCrossings(); ++c) {
    const int o = model.crossingDofOffset(c);
    x.segment<3>(o) = Q * x.segment<3>(o) + shift;
    x.segment<3>(o + 3) = Q * x.segment<3>(o + 3);
  }
  const double E0 = model.elasticEnergy();
  model.setSourceFrames(fr);
  model.setDoFs(x);
  REQUIRE(model.elasticEnergy() == Approx(E0).epsilon(1e-10));
  const auto f1 = model.crossingForces();
  for (int c = 0; c < model.numCrossings(); ++c) {
    INFO("crossing " << c);
    CHECK((f1[c].force - Q * f0[c].force).norm() <= 1e-9 * scale);
    CHECK((f1[c].torque - Q * f0[c].torque).norm() <= 1e-9 * scale);
    CHECK(f1[c].normal == Approx(f0[c].normal).margin(1e-9 * scale));
    CHECK(f1[c].tangential == Approx(f0[c].tangential).margin(1e-9 * scale));
  }
}
