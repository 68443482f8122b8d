// Tests of the discrete elastic rod stencils (weft/sim/rod_stencils.hpp): central-difference
// gradients and Hessians at random states (source frames away from the current state, random rest
// data), stiffness values, zero gradient at rest (straight ribbon, planar ring with matching rest
// curvature) and analytic energies (uniform twist, ring bent against its rest curvature).
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "core/test_sim_fd.hpp"
#include "weft/sim/rod_stencils.hpp"

using namespace weft::sim;  // NOLINT (test file)
using weft::test::fdCheck;
using weft::test::scalarVec;

namespace {
constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> N(0, 1);
  return Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized();
}
Eigen::Vector3d perp(const Eigen::Vector3d& t, std::mt19937& rng) {
  Eigen::Vector3d a = randomUnit(rng);
  return (a - a.dot(t) * t).normalized();
}

// A free rod (all vertices and thetas free), summing the stencils; for rest-state tests.
struct FreeRod {
  std::vector<Eigen::Vector3d> x;
  std::vector<double> theta, restLen, restKappa;  // restKappa per vertex
  std::vector<Eigen::Vector3d> srcT, srcR;
  std::vector<double> srcTwist;
  RibbonStiffness k;
  int n() const { return int(theta.size()); }
  void setSourceFromCurrent() {
    srcT.resize(n());
    srcR.resize(n());
    srcTwist.assign(n() + 1, 0.0);
    for (int j = 0; j < n(); ++j) srcT[j] = (x[j + 1] - x[j]).normalized();
    srcR[0] = (Eigen::Vector3d::UnitZ().cross(srcT[0])).normalized();
    for (int j = 1; j < n(); ++j) srcR[j] = parallelTransport(srcT[j - 1], srcT[j], srcR[j - 1]);
  }
  VertexFrames frames(int i) const { return {srcT[i - 1], srcR[i - 1], srcT[i], srcR[i], srcTwist[i]}; }
  VertexStiffness vk() const { return {k.bendInPlane, k.bendOutOfPlane, k.twist}; }
  double energy(VertexTerms terms = VertexTerms::Both, bool stretch = true) const {
    double E = 0;
    if (stretch)
      for (int j = 0; j < n(); ++j) {
        Vec7 v;
        v << x[j], x[j + 1], restLen[j];
        E += stretchEnergy(v, k.stretch, 1.0);
      }
    for (int i = 1; i < n(); ++i) {
      Vec14 v;
      v << x[i - 1], x[i], x[i + 1], theta[i - 1], theta[i], restLen[i - 1], restLen[i], restKappa[i];
      E += vertexEnergy(v, frames(i), vk(), terms);
    }
    return E;
  }
  // gradient over [x (3(n+1)), theta (n)]
  Eigen::VectorXd gradient() const {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(3 * (n() + 1) + n());
    const int to = 3 * (n() + 1);
    for (int j = 0; j < n(); ++j) {
      Vec7 v, gl;
      Mat7 H;
      v << x[j], x[j + 1], restLen[j];
      stretchEnergy(v, k.stretch, 1.0, gl, H);
      g.segment<6>(3 * j) += gl.head<6>();
    }
    for (int i = 1; i < n(); ++i) {
      Vec14 v, gl;
      Mat14 H;
      v << x[i - 1], x[i], x[i + 1], theta[i - 1], theta[i], restLen[i - 1], restLen[i], restKappa[i];
      vertexEnergy(v, frames(i), vk(), gl, H);
      g.segment<9>(3 * (i - 1)) += gl.head<9>();
      g[to + i - 1] += gl[9];
      g[to + i] += gl[10];
    }
    return g;
  }
};

RibbonStiffness sphereStiffness() { return ribbonStiffness(2000, 0.3, 0.117801, 0.0082461); }
}  // namespace

TEST_CASE("ribbon stiffnesses match the reference values for the sphere", "[sim][rod]") {
  const RibbonStiffness s = sphereStiffness();
  CHECK(s.stretch == Approx(1.943).epsilon(2e-3));
  CHECK(s.bendInPlane == Approx(2.25e-3).epsilon(5e-3));
  CHECK(s.bendOutOfPlane == Approx(1.10e-5).epsilon(1e-2));
  CHECK(s.twist == Approx(1.62e-5).epsilon(1e-2));
  // the torsion series tends to w t^3 / 3 (1 - 0.630 t / w) for thin strips, symmetric in w, t
  CHECK(rectangleTorsionConstant(1.0, 0.01) == Approx(1e-6 / 3 * (1 - 0.6302 * 0.01)).epsilon(1e-4));
  CHECK(rectangleTorsionConstant(2.0, 0.5) == Approx(rectangleTorsionConstant(0.5, 2.0)));
}

TEST_CASE("stretching stencil: gradient and Hessian match central differences", "[sim][rod]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int trial = 0; trial < 5; ++trial) {
    Vec7 v;
    v << U(rng), U(rng), U(rng), U(rng), U(rng), U(rng), 0.5 + 0.5 * std::abs(U(rng));
    Vec7 g;
    Mat7 H;
    stretchEnergy(v, 1.7, trial % 2 ? 0.5 : 1.0, g, H);
    REQUIRE(g.norm() > 1e-6);
    Vec7 u;
    for (int i = 0; i < 7; ++i) u[i] = U(rng);
    auto E = [&](double h) { return scalarVec(stretchEnergy(v + h * u, 1.7, trial % 2 ? 0.5 : 1.0)); };
    auto G = [&](double h) {
      Vec7 gg;
      Mat7 HH;
      stretchEnergy(v + h * u, 1.7, trial % 2 ? 0.5 : 1.0, gg, HH);
      return Eigen::VectorXd(gg);
    };
    const auto rg = fdCheck(E, scalarVec(g.dot(u)));
    INFO(rg.describe());
    CHECK(rg.bestError < 1e-6);
    CHECK(rg.secondOrder);
    const auto rh = fdCheck(G, H * u);
    INFO(rh.describe());
    CHECK(rh.bestError < 1e-6);
    CHECK(rh.secondOrder);
    CHECK((H - H.transpose()).norm() < 1e-12 * H.norm());
  }
}

TEST_CASE("vertex stencil (bending, twisting, both): derivatives match central differences",
          "[sim][rod]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-1, 1);
  const RibbonStiffness s = sphereStiffness();
  const VertexStiffness k{s.bendInPlane, s.bendOutOfPlane, s.twist * 50};
  for (VertexTerms terms : {VertexTerms::Bend, VertexTerms::Twist, VertexTerms::Both}) {
    for (int trial = 0; trial < 6; ++trial) {
      // a bent, twisted stencil with source frames rotated away from the current tangents
      Eigen::Vector3d x0(0, 0, 0), x1(0.1, 0.01 * U(rng), 0.01 * U(rng));
      Eigen::Vector3d x2 = x1 + 0.1 * (Eigen::Vector3d(1, 0.5 * U(rng), 0.5 * U(rng))).normalized();
      VertexFrames fr;
      const Eigen::Vector3d t0 = (x1 - x0).normalized(), t1 = (x2 - x1).normalized();
      fr.ts0 = (t0 + 0.2 * randomUnit(rng)).normalized();
      fr.ts1 = (t1 + 0.2 * randomUnit(rng)).normalized();
      fr.rs0 = perp(fr.ts0, rng);
      fr.rs1 = perp(fr.ts1, rng);
      fr.sourceTwist = 0;
      fr.sourceTwist = referenceTwist(t0, t1, fr);
      Vec14 v;
      v << x0, x1, x2, U(rng), U(rng), 0.1 * (1 + 0.3 * U(rng)), 0.1 * (1 + 0.3 * U(rng)), 0.2 * U(rng);
      Vec14 g;
      Mat14 H;
      const double E0 = vertexEnergy(v, fr, k, g, H, terms);
      CHECK(E0 == Approx(vertexEnergy(v, fr, k, terms)).epsilon(1e-12));
      REQUIRE(g.norm() > 1e-8);
      Vec14 u;
      for (int i = 0; i < 14; ++i) u[i] = U(rng) * (i < 9 ? 0.1 : 1.0);
      auto E = [&](double h) { return scalarVec(vertexEnergy(v + h * u, fr, k, terms)); };
      auto G = [&](double h) {
        Vec14 gg;
        Mat14 HH;
        vertexEnergy(v + h * u, fr, k, gg, HH, terms);
        return Eigen::VectorXd(gg);
      };
      const auto rg = fdCheck(E, scalarVec(g.dot(u)), 1e-2);
      INFO("terms " << int(terms) << " trial " << trial << ": " << rg.describe());
      CHECK(rg.bestError < 1e-6);
      CHECK(rg.secondOrder);
      const auto rh = fdCheck(G, H * u, 1e-2);
      INFO(rh.describe());
      CHECK(rh.bestError < 1e-6);
      CHECK(rh.secondOrder);
      CHECK((H - H.transpose()).norm() <= 1e-10 * H.norm());
    }
  }
}

TEST_CASE("vertex stencil: closed-form gradient and Hessian equal the forward-AD oracle", "[sim][rod]") {
  // Random states: strongly bent stencils (turning angles up to ~115 degrees), uneven edge lengths,
  // source frames from current (fresh) to far from the tangents, reference twists unwrapped by
  // multiples of 2 pi, all term selections.
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> U(-1, 1);
  const RibbonStiffness s = sphereStiffness();
  const VertexStiffness k{s.bendInPlane, s.bendOutOfPlane, s.twist * 50};
  int compared = 0;
  for (VertexTerms terms : {VertexTerms::Bend, VertexTerms::Twist, VertexTerms::Both}) {
    for (int trial = 0; trial < 40; ++trial) {
      const double bend = trial % 4 == 0 ? 0.05 : 1.6;
      const double stale = trial % 5 == 0 ? 0.0 : (trial % 5) * 0.25;  // 0: source = current tangents
      Eigen::Vector3d x0 = 0.1 * Eigen::Vector3d(U(rng), U(rng), U(rng));
      Eigen::Vector3d t0 = randomUnit(rng);
      Eigen::Vector3d x1 = x0 + 0.1 * (1 + 0.5 * U(rng)) * t0;
      Eigen::Vector3d t1 = (t0 + bend * (0.5 + 0.5 * std::abs(U(rng))) * perp(t0, rng)).normalized();
      Eigen::Vector3d x2 = x1 + 0.1 * (1 + 0.5 * U(rng)) * t1;
      VertexFrames fr;
      fr.ts0 = (t0 + stale * randomUnit(rng)).normalized();
      fr.ts1 = (t1 + stale * randomUnit(rng)).normalized();
      fr.rs0 = perp(fr.ts0, rng);
      fr.rs1 = perp(fr.ts1, rng);
      fr.sourceTwist = 0;
      fr.sourceTwist = referenceTwist(t0, t1, fr) + 2 * kPi * (trial % 3 - 1) + 0.3 * U(rng);
      Vec14 v;
      v << x0, x1, x2, 3 * U(rng), 3 * U(rng), 0.1 * (1 + 0.3 * U(rng)), 0.1 * (1 + 0.3 * U(rng)), 2 * U(rng);
      Vec14 g, gAD;
      Mat14 H, HAD;
      const double E = vertexEnergy(v, fr, k, g, H, terms);
      const double EAD = vertexEnergyAutoDiff(v, fr, k, gAD, HAD, terms);
      INFO("terms " << int(terms) << " trial " << trial);
      REQUIRE(gAD.norm() > 1e-6);
      CHECK(E == Approx(EAD).epsilon(1e-13));
      CHECK((g - gAD).norm() <= 1e-10 * gAD.norm());
      CHECK((H - HAD).norm() <= 1e-10 * HAD.norm());
      CHECK((H - HAD).cwiseAbs().maxCoeff() <= 1e-10 * HAD.cwiseAbs().maxCoeff());
      CHECK((H - H.transpose()).norm() <= 1e-12 * H.norm());
      // the state-only variant (Newton assembly): the (x, theta) entries bit for bit, design zero
      Vec14 gs;
      Mat14 Hs;
      const double Es = vertexEnergyStateDerivs(v, fr, k, gs, Hs, terms);
      CHECK(Es == E);
      CHECK(gs.head<11>() == g.head<11>());
      CHECK(Hs.topLeftCorner<11, 11>() == H.topLeftCorner<11, 11>());
      CHECK(gs.tail<3>().isZero(0.0));
      CHECK(Hs.rightCols<3>().isZero(0.0));
      CHECK(Hs.bottomRows<3>().isZero(0.0));
      CHECK(H.rightCols<3>().cwiseAbs().maxCoeff() > 0);  // the full variant does fill them
      ++compared;
    }
  }
  CHECK(compared == 120);
}

TEST_CASE("straight ribbon at rest has zero energy and zero gradient", "[sim][rod]") {
  FreeRod rod;
  const int n = 8;
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, -0.5).normalized();
  for (int i = 0; i <= n; ++i) rod.x.push_back(Eigen::Vector3d(0.3, -0.2, 0.1) + 0.1 * i * dir);
  rod.theta.assign(n, 0.7);
  rod.restLen.assign(n, 0.1);
  rod.restKappa.assign(n + 1, 0.0);
  rod.k = sphereStiffness();
  rod.setSourceFromCurrent();
  CHECK(rod.energy() == Approx(0).margin(1e-20));
  CHECK(rod.gradient().norm() < 1e-12);
}

TEST_CASE("planar ring with matching rest curvature is at rest; bent against it has the analytic energy",
          "[sim][rod]") {
  const int n = 12;       // edges of an open arc of a regular 24-gon
  const int sides = 24;
  const double R = 0.8;
  const double phi = 2 * kPi / sides;
  FreeRod rod;
  for (int i = 0; i <= n; ++i) rod.x.push_back(R * Eigen::Vector3d(std::cos(i * phi), std::sin(i * phi), 0));
  const double l = (rod.x[1] - rod.x[0]).norm();
  rod.restLen.assign(n, l);
  rod.k = sphereStiffness();
  // material frame with d2 = +z: r2 = t x r1 = z for srcR = z x t, so theta = 0 works
  rod.theta.assign(n, 0.0);
  rod.setSourceFromCurrent();
  const double kappa = 2 * std::tan(phi / 2);  // counter-clockwise about d2 = +z
  rod.restKappa.assign(n + 1, kappa);
  CHECK(rod.energy() == Approx(0).margin(1e-18));
  const Eigen::VectorXd g = rod.gradient();
  CHECK(g.norm() < 1e-11);
  // against the rest curvature: E = (n-1) * 2 B1 (2 kappa)^2 / (4 l) ... per vertex
  //   sum_j lbar/L^2 B1 (kappa - (-kappa))^2 = 2 * (1/(4l)) * B1 * 4 kappa^2 = 2 B1 kappa^2 / l
  rod.restKappa.assign(n + 1, -kappa);
  CHECK(rod.energy() == Approx((n - 1) * 2 * rod.k.bendInPlane * kappa * kappa / l).epsilon(1e-12));
  // turning the ribbon on its side (d2 in the plane) moves the curvature to the soft axis
  rod.restKappa.assign(n + 1, 0.0);
  rod.theta.assign(n, kPi / 2);
  CHECK(rod.energy(VertexTerms::Bend, false) ==
        Approx((n - 1) * 0.5 * rod.k.bendOutOfPlane * kappa * kappa / l).epsilon(1e-12));
}

TEST_CASE("uniformly twisted straight ribbon has the analytic twisting energy", "[sim][rod]") {
  const int n = 10;
  const double l = 0.05, tau = 3.0;  // twist rate (rad per unit length)
  FreeRod rod;
  for (int i = 0; i <= n; ++i) rod.x.push_back(Eigen::Vector3d(i * l, 0, 0));
  rod.restLen.assign(n, l);
  rod.restKappa.assign(n + 1, 0.0);
  rod.k = sphereStiffness();
  for (int j = 0; j < n; ++j) rod.theta.push_back(0.2 + tau * l * j);
  rod.setSourceFromCurrent();
  // E = sum_i beta (tau l)^2 / (2 l) = (n-1) beta tau^2 l / 2, the discrete form of 1/2 beta tau^2 length
  CHECK(rod.energy() == Approx((n - 1) * 0.5 * rod.k.twist * tau * tau * l).epsilon(1e-12));
  CHECK(rod.energy(VertexTerms::Bend) == Approx(0).margin(1e-20));
}
