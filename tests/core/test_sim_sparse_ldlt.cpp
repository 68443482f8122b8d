// Tests of the Newton solver's own sparse factorisations (SymmetricSolver with
// LinearSolverKind::SimplicialLDLT, core/src/sim/sparse_ldlt.cpp, and LinearSolverKind::Supernodal,
// core/src/sim/supernodal_llt.cpp; each test runs for both): on real weave Hessians (a closed torus grid of rings, the
// crossing graph a 2D mesh, so AMD leaves a dense trailing separator block) and on a 2D grid
// Laplacian, the solution equals Eigen's SimplicialLDLT solution to 1e-10, the dense trailing
// block and the parallel subtree schedule are exercised, the factor does not depend on the thread
// count (bit for bit), and an indefinite matrix is reported exactly when Eigen's LDL^T has a
// non-positive pivot. Random sparse matrices with dense rows (large supernodes, so the blocked
// Eigen kernels of the supernodal code run) check the solution against a dense LDL^T, the
// failure report on indefinite shifts and the thread independence.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <random>

#include "core/test_sim_fd.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
// the internal class, for the supernode structure without the dense tail
#include "../../core/src/sim/sparse_ldlt.hpp"
#include "../../core/src/sim/supernodal_llt.hpp"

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
  const auto kind = GENERATE(weft::sim::LinearSolverKind::SimplicialLDLT, weft::sim::LinearSolverKind::Supernodal);
  INFO("kind " << int(kind));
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
    weft::sim::SymmetricSolver s(kind);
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
  const auto kind = GENERATE(weft::sim::LinearSolverKind::SimplicialLDLT, weft::sim::LinearSolverKind::Supernodal);
  INFO("kind " << int(kind));
  SpMat H;
  Eigen::VectorXd M;
  weaveHessian(12, 8, H, M, 11);
  const double scale = H.diagonal().cwiseAbs().maxCoeff() / M.maxCoeff();
  for (int threads : {1, 2}) {
    weft::sim::SymmetricSolver s(kind);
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
  const auto kind = GENERATE(weft::sim::LinearSolverKind::SimplicialLDLT, weft::sim::LinearSolverKind::Supernodal);
  INFO("kind " << int(kind));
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
    weft::sim::SymmetricSolver s(kind);
    s.setThreads(threads);
    REQUIRE(s.factorize(A));
    CHECK(s.denseTailSize() > 16);
    CHECK((s.solve(b) - xe).norm() <= 1e-10 * xe.norm());
  }
}

namespace {
// Random symmetric sparse matrix (upper triangle): a banded part, random couplings and a few dense
// rows/columns (they end up in large supernodes and the dense tail), strictly diagonally dominant
// (so positive definite; the shift sweep of the test crosses into indefinite).
SpMat randomSparse(int n, int dense, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  std::uniform_int_distribution<int> R(0, n - 1);
  std::vector<Eigen::Triplet<double>> t;
  auto add = [&](int i, int j, double v) {
    if (i == j) return;
    t.emplace_back(std::min(i, j), std::max(i, j), v);
  };
  for (int i = 0; i < n; ++i) {
    for (int d = 1; d <= 3 && i + d < n; ++d) add(i, i + d, U(rng));
    add(i, R(rng), U(rng));
  }
  for (int r = 0; r < dense; ++r) {
    const int i = R(rng);
    for (int j = 0; j < n; j += 2) add(i, j, 0.1 * U(rng));
  }
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  // diagonal = row sums of |off-diagonal| (so A + c I is definite for c > 0), times a random factor
  Eigen::VectorXd rs = Eigen::VectorXd::Zero(n);
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(A, c); it; ++it) {
      rs[it.row()] += std::abs(it.value());
      rs[c] += std::abs(it.value());
    }
  std::vector<Eigen::Triplet<double>> d;
  for (int i = 0; i < n; ++i) d.emplace_back(i, i, rs[i] * (1 + 0.25 * (U(rng) + 1)) + 1e-3);
  SpMat D(n, n);
  D.setFromTriplets(d.begin(), d.end());
  SpMat S = A + D;
  S.makeCompressed();
  return S;
}
}  // namespace

TEST_CASE("supernodal LLT equals a dense LDLT on random sparse matrices, reports indefiniteness", "[sim][ldlt]") {
  for (unsigned seed : {1u, 2u, 3u}) {
    const int n = 400 + 150 * int(seed);
    const SpMat A0 = randomSparse(n, 6 + 4 * int(seed), seed);
    const SpMat full = A0.selfadjointView<Eigen::Upper>();
    const Eigen::MatrixXd dense = Eigen::MatrixXd(full);
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -2, 3);
    // the smallest eigenvalue, for shifts on either side of definiteness
    const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense, Eigen::EigenvaluesOnly).eigenvalues()[0];
    REQUIRE(lmin > 0);
    Eigen::VectorXd x1;
    for (int threads : {1, 2}) {
      INFO("seed " << seed << ", threads " << threads);
      weft::sim::SymmetricSolver s(weft::sim::LinearSolverKind::Supernodal);
      s.setThreads(threads);
      REQUIRE(s.factorize(A0));
      CHECK(s.denseTailSize() > 32);
      const Eigen::VectorXd x = s.solve(b);
      const Eigen::VectorXd xe = dense.ldlt().solve(b);
      CHECK((x - xe).norm() <= 1e-11 * xe.norm());
      if (threads == 1) x1 = x;
      else CHECK((x - x1).cwiseAbs().maxCoeff() == 0.0);
      // shifts A - c I: definite exactly when c < lmin (away from the boundary)
      for (double rel : {0.5, 0.9, 1.1, 2.0, 10.0}) {
        SpMat A = A0;
        for (int k = 0; k < n; ++k) A.coeffRef(k, k) -= rel * lmin;
        INFO("shift " << rel << " x lambda_min");
        CHECK(s.factorize(A) == (rel < 1));
      }
      // indefinite through one negative diagonal entry
      SpMat A = A0;
      A.coeffRef(n - 1, n - 1) = -1;
      CHECK_FALSE(s.factorize(A));
      // the factor stays reusable after failures
      REQUIRE(s.factorize(A0));
      CHECK((s.solve(b) - xe).norm() <= 1e-11 * xe.norm());
    }
  }
}

TEST_CASE("supernodal LLT without a dense tail: wide supernodes through the blocked kernels", "[sim][ldlt]") {
  const int n = 700;
  const SpMat A0 = randomSparse(n, 12, 7);
  const SpMat full = A0.selfadjointView<Eigen::Upper>();
  const Eigen::MatrixXd dense = Eigen::MatrixXd(full);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, 1, -1);
  const Eigen::VectorXd xe = dense.ldlt().solve(b);
  // the input form: permuted (AMD) and postordered, as SymmetricSolver prepares it
  Eigen::AMDOrdering<int> amd;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> Pinv;
  amd(full, Pinv);
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P = Pinv.inverse();
  SpMat Ap(n, n);
  Ap.selfadjointView<Eigen::Upper>() = A0.selfadjointView<Eigen::Upper>().twistedBy(P);
  {
    const std::vector<int> post = weft::sim::SparseLdlt::postorder(Ap);
    std::vector<int> q(post.size());
    for (size_t j = 0; j < post.size(); ++j) q[size_t(post[j])] = int(j);
    for (int k = 0; k < n; ++k) P.indices()[k] = q[size_t(P.indices()[k])];
    Pinv = P.inverse();
    Ap.selfadjointView<Eigen::Upper>() = A0.selfadjointView<Eigen::Upper>().twistedBy(P);
  }
  Ap.makeCompressed();
  for (int minTail : {0, 32}) {
    for (int threads : {1, 2}) {
      INFO("minTail " << minTail << ", threads " << threads);
      weft::sim::SupernodalLlt f;
      f.analyze(Ap, threads, minTail);
      if (minTail == 0) {
        CHECK(f.denseTailSize() == 0);
        CHECK(f.maxColumns() >= 12);
      }
      REQUIRE(f.factorize(Ap));
      Eigen::VectorXd x = P * b;
      f.solveInPlace(x.data());
      x = Pinv * x;
      CHECK((x - xe).norm() <= 1e-11 * xe.norm());
      SpMat A = Ap;
      A.coeffRef(n / 2, n / 2) = -1e-3;
      CHECK_FALSE(f.factorize(A));
    }
  }
}
