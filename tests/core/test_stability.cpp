// Tests of the stability analysis (weft/analysis/stability.hpp): a clamped strip compressed below
// and past its Euler buckling load (stable / unstable, and the critical strain against
// pi^2 E I / (E A L^2)), the rigid basis as null vectors of an equilibrium's Hessian, and the
// Lanczos eigenvalues of a small free weave against a dense solve of the same projected problem.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>

#include "core/test_sim_fd.hpp"
#include "weft/analysis/stability.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"

namespace {

using weft::analysis::analyzeStability;
using weft::analysis::StabilityOptions;

// Ribbon A: one segment along x from crossing c1 = (0,0,0) to c2 = (span,0,0); ribbon B: a short
// stub pair across each crossing (valence 3: A ends there). Both crossings fully fixed (9 DoFs
// each), passthrough (no thickness offset), so A is a strip clamped at both ends and the straight
// state stays an equilibrium under compression.
struct ClampedStrip {
  double span = 1.0, width = 0.05, thickness = 0.002;
  int resolution = 24;
  std::unique_ptr<weft::sim::WeaveModel> model;
  std::vector<int> fixed;
  int segA = -1;
  ClampedStrip() {
    weft::WeaveGraph g;
    g.nodes = {{0, 0, 0}, {span, 0, 0}, {0, -0.1, 0}, {0, 0.1, 0}, {span, -0.1, 0}, {span, 0.1, 0}};
    g.edges = {{{0, 1}}, {{2, 0}}, {{0, 3}}, {{4, 1}}, {{1, 5}}};
    weft::validateAndMergeGraph(g, "strip");
    weft::RibbonNetwork net = weft::RibbonNetwork::build(g, "strip");
    for (auto& c : net.crossings()) c.type = weft::CrossingType::Passthrough;
    weft::sim::WeaveMaterial mat;
    mat.width = width;
    mat.thickness = thickness;
    model = std::make_unique<weft::sim::WeaveModel>(net, resolution, mat);
    for (int c = 0; c < model->numCrossings(); ++c)
      for (int k = 0; k < 9; ++k) fixed.push_back(model->crossingDofOffset(c) + k);
    for (int s = 0; s < model->numSegments(); ++s) {
      const auto& P = model->segmentPoints(s);
      if (std::abs((P.back() - P.front()).x()) > 0.5 * span) segA = s;
    }
  }
  // Axial strain eps = 1 - span / restLength, straight state relaxed along the axis.
  void compress(double eps) {
    Eigen::VectorXd p = model->getDesign();
    p[model->restLengthIndex(segA)] = span / (1 - eps);
    model->setDesign(p);
    weft::sim::EquilibriumOptions eo;
    eo.fixedVariables = fixed;
    eo.gradientTolerance = 1e-12;
    eo.maxIterations = 50;
    auto r = weft::sim::solveEquilibrium(*model, eo);
    INFO(r.status << " |g| " << r.gradientNorm);
    REQUIRE((r.converged || r.gradientNorm < 1e-9));
  }
};

}  // namespace

TEST_CASE("a clamped strip is stable below its Euler load and unstable past it", "[analysis][stability]") {
  ClampedStrip strip;
  REQUIRE(strip.segA >= 0);
  StabilityOptions so;
  so.fixedVariables = strip.fixed;
  so.modes = 3;
  // clamped-clamped: P_cr = 4 pi^2 E I / L^2, I = w t^3 / 12, A = w t: eps_cr = pi^2 t^2 / (3 L^2)
  const double L = strip.span;
  const double epsCr = M_PI * M_PI * strip.thickness * strip.thickness / (3 * L * L);
  std::vector<double> eps{0, 0.5 * epsCr, 2 * epsCr};
  std::vector<double> lmin;
  for (double e : eps) {
    strip.compress(e);
    auto r = analyzeStability(*strip.model, so);
    INFO("eps " << e << " (" << e / epsCr << " eps_cr): " << r.status << ", lambda " << r.eigenvalues.front()
                << ", rel " << r.relative.front() << ", verdict " << r.verdict << ", shift " << r.shift);
    REQUIRE(r.converged);
    CHECK(r.rigidModesRemoved == 0);
    lmin.push_back(r.eigenvalues.front());
    if (e < epsCr) CHECK(r.verdict == "stable");
    else CHECK(r.verdict == "unstable");
  }
  // lambda_min falls linearly with the axial force: its zero is the numerical critical strain
  const double epsNum = eps[1] + (eps[2] - eps[1]) * lmin[1] / (lmin[1] - lmin[2]);
  INFO("eps_cr numerical " << epsNum << " vs Euler " << epsCr << " (lambda " << lmin[0] << ", " << lmin[1] << ", "
                           << lmin[2] << ")");
  CHECK(std::abs(epsNum / epsCr - 1) < 0.15);
}

TEST_CASE("stability of a free weave: rigid modes are null vectors, Lanczos matches a dense solve",
          "[analysis][stability]") {
  const auto net = weft::RibbonNetwork::build(weft::test::gridGraph(3, 3), "grid");
  weft::sim::WeaveModel model(net, 5, weft::test::material(0.08));
  // relax the straight initial state with one crossing pinned (removes the rigid motions)
  weft::sim::EquilibriumOptions eo;
  for (int k = 0; k < 6; ++k) eo.fixedVariables.push_back(model.crossingDofOffset(4) + k);
  eo.gradientTolerance = 1e-11;
  auto er = weft::sim::solveEquilibrium(model, eo);
  REQUIRE((er.converged || er.gradientNorm < 1e-8));
  model.updateSourceFrames();
  StabilityOptions so;
  so.modes = 5;
  auto r = analyzeStability(model, so);
  INFO(r.status << ", |g| " << r.gradientNorm << ", rigid residual " << r.rigidResidual);
  REQUIRE(r.converged);
  CHECK(r.rigidModesRemoved == 6);
  CHECK(r.rigidResidual < 1e-7);
  // dense: K = M^-1/2 H M^-1/2 on the complement of the M^1/2-scaled rigid basis
  Eigen::SparseMatrix<double> H;
  model.hessianXX(H);
  const Eigen::MatrixXd Hd = Eigen::MatrixXd(Eigen::SparseMatrix<double>(H.selfadjointView<Eigen::Upper>()));
  const Eigen::VectorXd M = model.lumpedMassDiagonal();
  const int n = model.numSimDofs();
  const Eigen::VectorXd D = M.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd K = D.asDiagonal() * Hd * D.asDiagonal();
  const auto R = weft::analysis::rigidMotionBasis(model);
  Eigen::MatrixXd B(n, 6);
  for (int k = 0; k < 6; ++k) B.col(k) = M.cwiseSqrt().cwiseProduct(R[k]);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
  const Eigen::MatrixXd Qfull = qr.householderQ();
  const Eigen::MatrixXd C = Qfull.rightCols(n - 6);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C.transpose() * K * C);
  REQUIRE(es.info() == Eigen::Success);
  for (int k = 0; k < 5; ++k) {
    INFO("mode " << k << ": Lanczos " << r.eigenvalues[k] << ", dense " << es.eigenvalues()[k]);
    CHECK(std::abs(r.eigenvalues[k] - es.eigenvalues()[k]) <= 1e-6 * std::abs(es.eigenvalues()[k]) + 1e-12 * r.scale);
  }
  // the mode is an eigenvector: H v = lambda M v
  const Eigen::VectorXd v = r.modes.front();
  const Eigen::VectorXd res = Hd * v - r.eigenvalues.front() * M.cwiseProduct(v);
  CHECK(res.norm() <= 1e-6 * (Hd * v).norm() + 1e-9 * r.scale * M.cwiseProduct(v).norm());
  // the full spectrum without deflation has 6 (near) zero eigenvalues below the first elastic one
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> full(K);
  for (int k = 0; k < 6; ++k) CHECK(std::abs(full.eigenvalues()[k]) < 1e-6 * std::abs(es.eigenvalues()[0]) + 1e-10 * r.scale);
}
