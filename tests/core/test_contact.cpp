// Tests of the stage-III contact objective (Ren, Panetta et al. 2021; reference-notes §8.2) and of
// the crossing-force derivatives behind it (WeaveModel::crossingGradients /
// crossingGradientsDerivative / crossingNormalDerivative, inverse::ContactObjective):
//  * crossingGradients at omega = 0 are minus crossingForces' force and torque;
//  * the derivative of sum_J w_J . G_J along random directions in x and in p matches central
//    differences of crossingGradients (all 9 joint components, both labels) and of the forces of
//    crossingForces itself (which re-centres the frames; compared at an equilibrium);
//  * C and its gradients w.r.t. x and p match central differences at random non-equilibrium states
//    (omega != 0 and = 0) with the normal activation on at several crossings, interior and
//    boundary weights, relative error <= 1e-6 at the best step and O(h^2) seen.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <random>

#include "core/test_sim_fd.hpp"
#include "weft/inverse/contact.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"

using weft::test::fdCheck;
using weft::test::perturbDesign;
using weft::test::perturbState;
using weft::test::gridGraph;
using weft::test::material;
using weft::test::scalarVec;
using weft::test::torusGraph;

namespace {


Eigen::VectorXd randomVector(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = U(rng);
  return v;
}

// A design direction scaled per kind: rest curvatures O(1), lengths relative to L.
Eigen::VectorXd designDirection(const weft::sim::WeaveModel& m, std::mt19937& rng) {
  Eigen::VectorXd d = randomVector(m.numDesignDofs(), rng);
  for (int s = 0; s < m.numSegments(); ++s) d[m.restLengthIndex(s)] *= 0.2 * m.getDesign()[m.restLengthIndex(s)];
  return d;
}

std::vector<Eigen::Matrix<double, 9, 1>> randomWeights(int J, std::mt19937& rng) {
  std::vector<Eigen::Matrix<double, 9, 1>> w(J);
  for (auto& v : w) v = randomVector(9, rng);
  return w;
}

double weighted(const std::vector<Eigen::Matrix<double, 9, 1>>& G, const std::vector<Eigen::Matrix<double, 9, 1>>& w) {
  double r = 0;
  for (size_t c = 0; c < G.size(); ++c) r += w[c].dot(G[c]);
  return r;
}

// eps in the widest gap of the separation forces near their median (no kink within the FD steps)
double thresholdBetween(std::vector<double> fn) {
  std::sort(fn.begin(), fn.end());
  const size_t m = fn.size() / 2;
  size_t best = m;
  double gap = -1;
  for (size_t k = std::max<size_t>(1, m / 2); k + 1 < fn.size() && k <= m + m / 2; ++k)
    if (fn[k + 1] - fn[k] > gap) {
      gap = fn[k + 1] - fn[k];
      best = k;
    }
  return 0.5 * (fn[best] + fn[best + 1]);
}

struct Case {
  bool torus;
  weft::RibbonNetwork net;
  weft::sim::WeaveModel model;
  explicit Case(bool t)
      : torus(t),
        net(weft::RibbonNetwork::build(t ? torusGraph(6, 4) : gridGraph(5, 4), "net")),
        model(net, t ? 5 : 6, material(t ? 0.15 : 0.08)) {}
};

}  // namespace

TEST_CASE("crossingGradients at omega = 0 are minus crossingForces", "[contact]") {
  Case k(true);
  std::mt19937 rng(5);
  perturbDesign(k.model, rng, 0.2);
  perturbState(k.model, rng, 0.01);
  k.model.updateSourceFrames();
  for (int label : {weft::kLabelA, weft::kLabelB}) {
    const auto G = k.model.crossingGradients(label);
    const auto F = k.model.crossingForces(label);
    double scale = 0;
    for (auto& f : F) scale = std::max(scale, f.force.norm());
    REQUIRE(scale > 1e-4);
    for (int c = 0; c < k.model.numCrossings(); ++c) {
      CHECK((G[c].head<3>() + F[c].force).norm() <= 1e-12 * scale);
      CHECK((G[c].segment<3>(3) + F[c].torque).norm() <= 1e-12 * scale);
    }
  }
}

TEST_CASE("derivative of the weighted crossing gradients matches central differences in x and p", "[contact]") {
  for (int torus = 0; torus < 2; ++torus) {
    Case k(torus);
    weft::sim::WeaveModel& m = k.model;
    std::mt19937 rng(41 + torus);
    perturbDesign(m, rng, 0.2);
    perturbState(m, rng, 0.01);  // omega != 0: exact for any state at the current frames
    const Eigen::VectorXd x0 = m.getDoFs(), p0 = m.getDesign();
    const int nx = m.numSimDofs();
    for (int label : {weft::kLabelA, weft::kLabelB}) {
      const auto w = randomWeights(m.numCrossings(), rng);
      m.setDoFs(x0);
      m.setDesign(p0);
      const Eigen::VectorXd D = m.crossingGradientsDerivative(label, w);
      REQUIRE(D.size() == nx + m.numDesignDofs());
      for (int part = 0; part < 2; ++part) {  // 0: x, 1: p
        const Eigen::VectorXd u = part == 0 ? randomVector(nx, rng) : designDirection(m, rng);
        const double exact = part == 0 ? D.head(nx).dot(u) : D.tail(m.numDesignDofs()).dot(u);
        REQUIRE(std::abs(exact) > 1e-6);
        auto f = [&](double h) {
          if (part == 0) {
            m.setDesign(p0);
            m.setDoFs(x0 + h * u);
          } else {
            m.setDoFs(x0);
            m.setDesign(p0 + h * u);
            m.setDoFs(x0);
          }
          return scalarVec(weighted(m.crossingGradients(label), w));
        };
        const auto r = fdCheck(f, scalarVec(exact), part == 0 ? 1e-3 : 1e-2);
        INFO((torus ? "torus" : "grid") << " label " << label << (part ? " p: " : " x: ") << r.describe());
        CHECK(r.bestError <= 1e-6);
        CHECK(r.secondOrder);
      }
    }
    m.setDoFs(x0);
    m.setDesign(p0);
  }
}

// crossingForces re-centres the reference frames at every evaluated state. The force depends on
// the frames only through the reference directors' transport, i.e. through edge twists that
// multiply dE/dtheta of the free edges: at an equilibrium (dE/dtheta = 0) the re-centred and the
// fixed-frame forces have the same first derivatives, so this comparison is made there.
TEST_CASE("force derivative agrees with central differences of crossingForces itself", "[contact]") {
  Case k(false);
  weft::sim::WeaveModel& m = k.model;
  std::mt19937 rng(77);
  perturbDesign(m, rng, 0.3);  // rest curvatures: a stressed equilibrium
  {
    int held = -1;
    for (int c = 0; c < m.numCrossings() && held < 0; ++c)
      if (k.net.crossings()[c].valence == 4) held = c;
    REQUIRE(held >= 0);
    weft::sim::EquilibriumOptions opt;
    opt.gradientTolerance = 1e-11;
    for (int d = 0; d < 9; ++d) opt.fixedVariables.push_back(m.crossingDofOffset(held) + d);
    const auto res = weft::sim::solveEquilibrium(m, opt);
    INFO(res.status << ", |g| = " << res.gradientNorm);
    REQUIRE((res.converged || res.gradientNorm < 1e-8));
  }
  m.updateSourceFrames();  // omega = 0, where crossingForces needs no re-centring
  const Eigen::VectorXd x0 = m.getDoFs(), p0 = m.getDesign();
  const int nx = m.numSimDofs();
  // weights on the positions only: sum_J w_J . G_J = -sum_J w_J . force_J, configuration-only
  auto w = randomWeights(m.numCrossings(), rng);
  for (auto& v : w) v.tail<6>().setZero();
  const Eigen::VectorXd D = m.crossingGradientsDerivative(weft::kLabelA, w);
  for (int part = 0; part < 2; ++part) {
    const Eigen::VectorXd u = part == 0 ? randomVector(nx, rng) : designDirection(m, rng);
    const double exact = part == 0 ? D.head(nx).dot(u) : D.tail(m.numDesignDofs()).dot(u);
    REQUIRE(std::abs(exact) > 1e-6);
    auto f = [&](double h) {
      m.setDesign(part == 0 ? p0 : Eigen::VectorXd(p0 + h * u));
      m.setDoFs(part == 0 ? Eigen::VectorXd(x0 + h * u) : x0);
      const auto F = m.crossingForces(weft::kLabelA);
      double r = 0;
      for (int c = 0; c < m.numCrossings(); ++c) r -= w[c].head<3>().dot(F[c].force);
      return scalarVec(r);
    };
    const auto r = fdCheck(f, scalarVec(exact), part == 0 ? 1e-3 : 1e-2);
    INFO((part ? "p: " : "x: ") << r.describe());
    CHECK(r.bestError <= 1e-6);
    CHECK(r.secondOrder);
  }
  m.setDoFs(x0);
  m.setDesign(p0);
}

TEST_CASE("crossing normal derivative matches central differences in omega", "[contact]") {
  Case k(true);
  std::mt19937 rng(3);
  perturbState(k.model, rng, 0.02);
  const Eigen::VectorXd x0 = k.model.getDoFs();
  for (int c : {0, 7, 13}) {
    const Eigen::Matrix3d D = k.model.crossingNormalDerivative(c);
    const Eigen::Vector3d u = randomVector(3, rng);
    auto f = [&](double h) {
      Eigen::VectorXd x = x0;
      x.segment<3>(k.model.crossingDofOffset(c) + 3) += h * u;
      k.model.setDoFs(x);
      return Eigen::VectorXd(k.model.crossingNormal(c));
    };
    const auto r = fdCheck(f, D * u, 1e-2);
    INFO("crossing " << c << ": " << r.describe());
    CHECK(r.bestError <= 1e-7);
    CHECK(r.secondOrder);
  }
  k.model.setDoFs(x0);
}

TEST_CASE("contact objective: gradients w.r.t. x and p match central differences", "[contact]") {
  for (int variant = 0; variant < 3; ++variant) {
    // 0: torus (all interior), omega != 0; 1: torus at omega = 0; 2: grid with boundary weights
    Case k(variant < 2);
    weft::sim::WeaveModel& m = k.model;
    std::mt19937 rng(100 + variant);
    perturbDesign(m, rng, 0.2);
    perturbState(m, rng, 0.01);
    if (variant == 1) m.updateSourceFrames();
    const auto F = m.crossingGradients(weft::kLabelA);
    std::vector<double> fn;
    for (int c = 0; c < m.numCrossings(); ++c) {
      const double s = k.net.crossings()[c].type == weft::CrossingType::AOverB ? 1.0 : -1.0;
      fn.push_back(-s * m.crossingNormal(c).dot(F[c].head<3>()));
    }
    weft::inverse::ContactWeights w;
    w.normal = 10;
    w.tangential = 1;
    w.torque = 0.5;
    if (variant == 2) {
      w.boundaryNormal = 2;
      w.boundaryTangential = 0.5;
      w.boundaryTorque = 0.1;
    }
    w.threshold = thresholdBetween(fn);
    int active = 0;
    for (double v : fn) active += v > w.threshold;
    INFO("variant " << variant << ": " << active << " of " << fn.size() << " crossings active");
    REQUIRE(active >= 3);
    weft::inverse::ContactObjective C(m, w);
    const Eigen::VectorXd x0 = m.getDoFs(), p0 = m.getDesign();
    Eigen::VectorXd gx, gp;
    const double C0 = C.evaluate(m, &gx, &gp);
    REQUIRE(C0 > 0);
    REQUIRE(gx.norm() > 0);
    REQUIRE(gp.norm() > 0);
    for (int part = 0; part < 2; ++part) {
      const Eigen::VectorXd u = part == 0 ? randomVector(m.numSimDofs(), rng) : designDirection(m, rng);
      const double exact = part == 0 ? gx.dot(u) : gp.dot(u);
      REQUIRE(std::abs(exact) > 1e-8 * C0);
      auto f = [&](double h) {
        m.setDesign(part == 0 ? p0 : Eigen::VectorXd(p0 + h * u));
        m.setDoFs(part == 0 ? Eigen::VectorXd(x0 + h * u) : x0);
        return scalarVec(C.evaluate(m, nullptr, nullptr));
      };
      const auto r = fdCheck(f, scalarVec(exact), part == 0 ? 1e-4 : 1e-3);
      INFO((part ? "p: " : "x: ") << r.describe());
      CHECK(r.bestError <= 1e-6);
      CHECK(r.secondOrder);
    }
    m.setDoFs(x0);
    m.setDesign(p0);
  }
}

TEST_CASE("contact threshold: 75th percentile clamped to <= 0", "[contact]") {
  CHECK(weft::inverse::contactThreshold({1, 2, 3, 4, 5}) == Approx(0.0));
  CHECK(weft::inverse::contactThreshold({-5, -4, -3, -2, -1}) == Approx(-2.0));
  CHECK(weft::inverse::contactThreshold({-4, -3, -2, -1}) == Approx(-1.75));
  CHECK(weft::inverse::contactThreshold({}) == 0.0);
}
