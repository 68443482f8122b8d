// Tests of the Newton solver's sparse LDL^T (SymmetricSolver with LinearSolverKind::SimplicialLDLT,
// core/src/sim/sparse_ldlt.cpp): on real weave Hessians (a closed torus grid of rings, the
// crossing graph a 2D mesh, so AMD leaves a dense trailing separator block) and on a 2D grid
// Laplacian, the solution equals Eigen's SimplicialLDLT solution to 1e-10, the dense trailing
// block and the parallel subtree schedule are exercised, the factor does not depend on the thread
// count (bit for bit), and an indefinite matrix is reported exactly when Eigen's LDL^T has a
// non-positive pivot.
#include <catch2/catch.hpp>

#include <Eigen/SparseCholesky>
#include <random>

#include "core/test_sim_fd.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"

namespace {
using SpMat = Eigen::SparseMatrix<double>;

// Hessian (upper triangle) of a torus-grid weave at a perturbed state, and its lumped mass.
void weaveHessian(int m, int k, SpMat& H, Eigen::VectorXd& M, unsigned seed) {
  const auto net = weft::RibbonNetwork::build(weft::test::torusGraph(m, k), "torus");
  weft::sim::WeaveModel model(net, 6, weft::test::material(0.08));
  weft::sim::AttractionSettings att;
  att.weight = 100;
  model.setAttraction(att);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  Eigen::VectorXd x = model.getDoFs();
  for (int i = 0; i < x.size(); ++i) x[i] += 0.01 * U(rng);
  model.setDoFs(x);
  model.updateSourceFrames();
  Eigen::VectorXd g;
  model.derivativesXX(g, H);
  M = model.lumpedMassDiagonal();
}

SpMat shifted(const SpMat& H, const Eigen::VectorXd& M, double tau) {
  SpMat A = H;
  for (int c = 0; c < A.outerSize(); ++c)
    for (SpMat::InnerIterator it(A, c); it; ++it)
      if (it.row() == it.col()) it.valueRef() += tau * M[c];
  return A;
}

// Eigen's SimplicialLDLT on the same upper triangle: positive definite iff all pivots > 0.
bool eigenDefinite(const SpMat& A, Eigen::VectorXd* x, const Eigen::VectorXd& b) {
  Eigen::SimplicialLDLT<SpMat, Eigen::Upper> ldlt(A);
  if (ldlt.info() != Eigen::Success) return false;
  if ((ldlt.vectorD().array() <= 0).any()) return false;
  if (x) *x = ldlt.solve(b);
  return true;
}
}  // namespace

TEST_CASE("sparse LDLT equals Eigen's SimplicialLDLT on weave Hessians, any thread count", "[sim][ldlt]") {
  SpMat H;
  Eigen::VectorXd M;
  weaveHessian(14, 10, H, M, 3);
  const int n = int(H.rows());
  REQUIRE(n > 3000);
  const double scale = H.diagonal().cwiseAbs().maxCoeff() / M.maxCoeff();
  // find a shift that makes it definite (by Eigen's factorisation) and one that does not
  double tauBad = 0, tauGood = 1e-8;
  while (!eigenDefinite(shifted(H, M, tauGood * scale), nullptr, Eigen::VectorXd())) {
    tauBad = tauGood;
    tauGood *= 4;
    REQUIRE(tauGood < 1e6);
  }
  INFO("n = " << n << ", definite from tau = " << tauGood);
  std::mt19937 rng(5);
  std::normal_distribution<double> N01;
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b[i] = N01(rng);
  const SpMat A = shifted(H, M, tauGood * scale);
  Eigen::VectorXd xe;
  REQUIRE(eigenDefinite(A, &xe, b));
  Eigen::VectorXd x1;
  for (int threads : {1, 2}) {
    weft::sim::SymmetricSolver s(weft::sim::LinearSolverKind::SimplicialLDLT);
    s.setThreads(threads);
    // the first factorisation (analysis) on the indefinite matrix, then the definite one
    if (tauBad > 0) CHECK_FALSE(s.factorize(shifted(H, M, tauBad * scale)));
    REQUIRE(s.factorize(A));
    CHECK(s.denseTailSize() > 16);  // the dense trailing block is exercised
    const Eigen::VectorXd x = s.solve(b);
    INFO("threads " << threads << ", dense tail " << s.denseTailSize());
    CHECK((x - xe).norm() <= 1e-10 * xe.norm());
    CHECK((A.selfadjointView<Eigen::Upper>() * x - b).norm() <= 1e-9 * b.norm());
    if (threads == 1) x1 = x;
    else CHECK((x - x1).cwiseAbs().maxCoeff() == 0.0);  // the factor does not depend on the schedule
    // the factor is reusable: a second definite factorisation with other values
    REQUIRE(s.factorize(shifted(H, M, 2 * tauGood * scale)));
    Eigen::VectorXd xe2;
    REQUIRE(eigenDefinite(shifted(H, M, 2 * tauGood * scale), &xe2, b));
    CHECK((s.solve(b) - xe2).norm() <= 1e-10 * xe2.norm());
  }
}

TEST_CASE("sparse LDLT reports indefiniteness as Eigen's pivots do", "[sim][ldlt]") {
  SpMat H;
  Eigen::VectorXd M;
  weaveHessian(12, 8, H, M, 11);
  const double scale = H.diagonal().cwiseAbs().maxCoeff() / M.maxCoeff();
  for (int threads : {1, 2}) {
    weft::sim::SymmetricSolver s(weft::sim::LinearSolverKind::SimplicialLDLT);
    s.setThreads(threads);
    int agree = 0, definite = 0, indefinite = 0;
    for (double tau = 1e-9; tau < 1e5; tau *= 3) {
      const SpMat A = shifted(H, M, tau * scale);
      const bool e = eigenDefinite(A, nullptr, Eigen::VectorXd());
      const bool ours = s.factorize(A);
      agree += e == ours;
      (e ? definite : indefinite) += 1;
    }
    CHECK(definite > 0);
    CHECK(indefinite > 0);
    CHECK(agree == definite + indefinite);
    // a matrix that is negative definite in its trailing block only
    SpMat A = shifted(H, M, 1e5 * scale);
    A.coeffRef(A.rows() - 1, A.cols() - 1) = -1;
    CHECK_FALSE(s.factorize(A));
    CHECK_FALSE(eigenDefinite(A, nullptr, Eigen::VectorXd()));
  }
}

TEST_CASE("sparse LDLT on a 2D grid Laplacian (a dense separator tail)", "[sim][ldlt]") {
  const int m = 70, n = m * m;
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const int k = j * m + i;
      t.emplace_back(k, k, 4.01 + 0.001 * (k % 7));
      if (i > 0) t.emplace_back(k - 1, k, -1.0);
      if (j > 0) t.emplace_back(k - m, k, -1.0);
    }
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1, 2), xe;
  REQUIRE(eigenDefinite(A, &xe, b));
  for (int threads : {1, 2}) {
    weft::sim::SymmetricSolver s(weft::sim::LinearSolverKind::SimplicialLDLT);
    s.setThreads(threads);
    REQUIRE(s.factorize(A));
    CHECK(s.denseTailSize() > 16);
    CHECK((s.solve(b) - xe).norm() <= 1e-10 * xe.norm());
  }
}
