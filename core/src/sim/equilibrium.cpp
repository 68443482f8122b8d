// Newton equilibrium solver; see equilibrium.hpp for the method and reference-notes §5.
#include "weft/sim/equilibrium.hpp"

#include <dlfcn.h>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace weft::sim {

struct SymmetricSolver::Impl {
  using SpMat = Eigen::SparseMatrix<double>;
  Eigen::CholmodSupernodalLLT<SpMat, Eigen::Upper> cholmod;
  // SimplicialLDLT on the AMD-permuted matrix, permuted once per pattern: Eigen's own AMD variant
  // re-permutes the whole matrix on every factorisation. Pinv/P and the permuted upper triangle
  // are formed exactly as Eigen's SimplicialCholeskyBase does, then refilled by a value gather.
  Eigen::SimplicialLDLT<SpMat, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P, Pinv;
  SpMat Hp;
  std::vector<int> gather;  // Hp value k = H value gather[k]
  bool analysed = false;
};

namespace {
// CHOLMOD's supernodal BLAS calls are small here; OpenBLAS worker threads only spin (measured:
// ~5x the system time on regular_torus_1). Limit OpenBLAS to one thread when it is the BLAS.
void limitBlasThreads() {
  static const bool done = [] {
    using SetThreads = void (*)(int);
    if (auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(1);
    return true;
  }();
  (void)done;
}
}  // namespace

SymmetricSolver::SymmetricSolver(LinearSolverKind kind) : m_kind(kind), m_impl(std::make_unique<Impl>()) {
  if (m_kind == LinearSolverKind::Auto) m_kind = LinearSolverKind::Cholmod;
  if (m_kind == LinearSolverKind::Cholmod) limitBlasThreads();
  m_impl->cholmod.cholmod().print = 0;  // the core never prints; failures are return values
}
SymmetricSolver::~SymmetricSolver() = default;

bool SymmetricSolver::factorize(const Eigen::SparseMatrix<double>& H) {
  if (m_kind == LinearSolverKind::Cholmod) {
    if (!m_impl->analysed) m_impl->cholmod.analyzePattern(H);
    m_impl->analysed = true;
    m_impl->cholmod.factorize(H);
    return m_impl->cholmod.info() == Eigen::Success;
  }
  Impl& I = *m_impl;
  if (!I.analysed) {
    {
      Impl::SpMat C;
      C = H.selfadjointView<Eigen::Upper>();
      Eigen::AMDOrdering<int> amd;
      amd(C, I.Pinv);
    }
    I.P = I.Pinv.inverse();
    Impl::SpMat idx = H;
    for (Eigen::Index k = 0; k < idx.nonZeros(); ++k) idx.valuePtr()[k] = double(k);
    I.Hp.resize(H.rows(), H.cols());
    I.Hp.selfadjointView<Eigen::Upper>() = idx.selfadjointView<Eigen::Upper>().twistedBy(I.P);
    I.Hp.makeCompressed();
    I.gather.resize(I.Hp.nonZeros());
    for (Eigen::Index k = 0; k < I.Hp.nonZeros(); ++k) I.gather[k] = int(I.Hp.valuePtr()[k]);
    I.ldlt.analyzePattern(I.Hp);
    I.analysed = true;
  }
  for (size_t k = 0; k < I.gather.size(); ++k) I.Hp.valuePtr()[k] = H.valuePtr()[I.gather[k]];
  I.ldlt.factorize(I.Hp);
  if (I.ldlt.info() != Eigen::Success) return false;
  const auto& D = m_impl->ldlt.vectorD();
  return D.size() == 0 || D.minCoeff() > 0;
}

Eigen::VectorXd SymmetricSolver::solve(const Eigen::VectorXd& b) const {
  if (m_kind == LinearSolverKind::Cholmod) return m_impl->cholmod.solve(b);
  const Eigen::VectorXd pb = m_impl->P * b;
  const Eigen::VectorXd y = m_impl->ldlt.solve(pb);
  return m_impl->Pinv * y;
}

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Largest eigenvalue magnitude of a symmetric matrix stored as its upper triangle (power method).
double spectralNormEstimate(const Eigen::SparseMatrix<double>& H) {
  Eigen::VectorXd v = Eigen::VectorXd::Ones(H.rows()).normalized();
  double lambda = 0;
  for (int it = 0; it < 30; ++it) {
    Eigen::VectorXd w = H.selfadjointView<Eigen::Upper>() * v;
    const double nw = w.norm();
    if (!(nw > 0)) return 1.0;
    if (std::abs(nw - lambda) < 1e-3 * nw) {
      lambda = nw;
      break;
    }
    lambda = nw;
    v = w / nw;
  }
  return lambda;
}
}  // namespace

EquilibriumResult solveEquilibrium(WeaveModel& model, const EquilibriumOptions& opt) {
  const auto t0 = Clock::now();
  EquilibriumResult res;
  const int N = model.numSimDofs();
  LinearSolverKind kind = opt.solver;
  if (kind == LinearSolverKind::Auto)
    kind = N >= opt.autoCholmodMinSize ? LinearSolverKind::Cholmod : LinearSolverKind::SimplicialLDLT;
  res.solver = kind == LinearSolverKind::Cholmod ? "cholmod" : "simplicial_ldlt";
  SymmetricSolver solver(kind);

  // bounds and fixed variables
  Eigen::VectorXd lower = Eigen::VectorXd::Constant(N, -std::numeric_limits<double>::infinity());
  if (opt.boundTerminalLengths)
    for (int i : model.terminalLengthDofs()) lower[i] = opt.lengthBoundFactor * model.initialMinRestLength();
  std::vector<char> fixed(N, 0);
  for (int i : opt.fixedVariables)
    if (i >= 0 && i < N) fixed[i] = 1;
  {
    Eigen::VectorXd x = model.getDoFs();
    bool moved = false;
    for (int i = 0; i < N; ++i)
      if (x[i] < lower[i]) {
        x[i] = lower[i];
        moved = true;
      }
    if (moved) model.setDoFs(x);
  }

  Eigen::SparseMatrix<double> H;
  Eigen::VectorXd g;
  std::vector<int> diagSlot;
  double betaShift = opt.beta, normH = 0, traceH = 0, normM = 0;
  bool lastIndefinite = false;
  Eigen::VectorXd M;

  for (int it = 0;; ++it) {
    model.updateSourceFrames();
    Eigen::VectorXd x = model.getDoFs();
    const double E = model.energy();
    const auto ta = Clock::now();
    model.derivativesXX(g, H);
    res.assemblySeconds += since(ta);
    if (!std::isfinite(E) || !g.allFinite()) {
      res.status = "non-finite energy or gradient";
      break;
    }
    // active bounds: at the lower bound with the gradient pushing further down
    std::vector<char> frozen = fixed;
    for (int i = 0; i < N; ++i)
      if (x[i] <= lower[i] * (1 + 1e-12) + 1e-300 && g[i] > 0) frozen[i] = 1;
    Eigen::VectorXd gf = g;
    for (int i = 0; i < N; ++i)
      if (frozen[i]) gf[i] = 0;
    const double gnorm = gf.norm();
    EquilibriumIteration rep;
    rep.iteration = it;
    rep.energy = E;
    rep.gradientNorm = gnorm;
    res.energy = E;
    res.gradientNorm = gnorm;
    res.iterations = it;
    if (gnorm < opt.gradientTolerance && !lastIndefinite) {
      rep.seconds = since(t0);
      res.history.push_back(rep);
      if (opt.callback) opt.callback(rep);
      res.converged = true;
      res.status = "converged";
      break;
    }
    if (it >= opt.maxIterations) {
      rep.seconds = since(t0);
      res.history.push_back(rep);
      if (opt.callback) opt.callback(rep);
      res.status = "iteration limit";
      break;
    }
    // identity rows for frozen variables (keeps the pattern)
    if (diagSlot.empty()) {
      diagSlot.resize(N);
      for (int c = 0; c < N; ++c) {
        const int* inner = H.innerIndexPtr();
        const int b = H.outerIndexPtr()[c], e = H.outerIndexPtr()[c + 1];
        diagSlot[c] = int(std::lower_bound(inner + b, inner + e, c) - inner);
      }
    }
    for (int c = 0; c < N; ++c)
      for (int k = H.outerIndexPtr()[c]; k < H.outerIndexPtr()[c + 1]; ++k) {
        const int r = H.innerIndexPtr()[k];
        if (frozen[r] || frozen[c]) H.valuePtr()[k] = (r == c) ? 1.0 : 0.0;
      }
    if (M.size() == 0) M = model.lumpedMassDiagonal();  // the metric, once per solve
    const double tr = H.diagonal().sum();
    if (normH == 0 || std::abs(tr - traceH) > 0.5 * std::abs(traceH)) {
      normH = spectralNormEstimate(H);
      traceH = tr;
    }
    if (normM == 0) normM = M.maxCoeff();
    const double scale = normH / normM;
    // factorise, shifting by tau * scale * M until positive definite
    const auto tf = Clock::now();
    double tau = 0;
    Eigen::VectorXd base(N);
    for (int c = 0; c < N; ++c) base[c] = H.valuePtr()[diagSlot[c]];
    bool ok = false;
    if (lastIndefinite && betaShift > opt.skipUnshiftedAbove) {
      // the previous Hessian needed a sizeable shift: start from it (saves a failing factorisation)
      tau = betaShift;
      for (int c = 0; c < N; ++c) H.valuePtr()[diagSlot[c]] = base[c] + (frozen[c] ? 0.0 : tau * scale * M[c]);
    }
    ok = solver.factorize(H);
    while (!ok) {
      tau = std::max(4 * tau, betaShift);
      if (tau > 1e80) break;
      for (int c = 0; c < N; ++c) H.valuePtr()[diagSlot[c]] = base[c] + (frozen[c] ? 0.0 : tau * scale * M[c]);
      ok = solver.factorize(H);
    }
    res.factorSeconds += since(tf);
    if (!ok) {
      res.status = "Hessian modification failed";
      break;
    }
    lastIndefinite = tau > 0;
    if (tau > 0) betaShift = std::max(tau / 2, std::min(opt.beta, 1e-10));
    rep.shift = tau;
    Eigen::VectorXd d = solver.solve(-gf);
    for (int i = 0; i < N; ++i)
      if (frozen[i]) d[i] = 0;
    if (!d.allFinite() || gf.dot(d) >= 0) d = -gf.cwiseQuotient(M);  // safeguard
    // projected backtracking line search
    auto project = [&](const Eigen::VectorXd& y) {
      Eigen::VectorXd z = y;
      for (int i = 0; i < N; ++i) z[i] = std::max(z[i], lower[i]);
      return z;
    };
    double alpha = 1.0;
    bool accepted = false;
    for (int attempt = 0; attempt <= opt.gradientFallbackSteps && !accepted; ++attempt) {
      if (attempt > 0) {
        d = -gf.cwiseQuotient(M);  // gradient descent in the mass metric
        alpha = 1.0;
        // scale so that the first trial moves at most ~ one rest length
        const double dn = d.lpNorm<Eigen::Infinity>();
        if (dn > 0) alpha = std::min(1.0, model.initialMinRestLength() / dn);
      }
      for (int bt = 0; bt <= opt.maxBacktracks; ++bt) {
        const Eigen::VectorXd xt = project(x + alpha * d);
        model.setDoFs(xt);
        const double Et = model.energy();
        if (std::isfinite(Et) && Et <= E + opt.armijo * g.dot(xt - x)) {
          accepted = true;
          break;
        }
        alpha *= 0.5;
      }
    }
    if (!accepted) {
      model.setDoFs(x);
      rep.seconds = since(t0);
      res.history.push_back(rep);
      if (opt.callback) opt.callback(rep);
      res.status = "line search failed";
      break;
    }
    rep.stepLength = alpha;
    rep.seconds = since(t0);
    res.history.push_back(rep);
    if (opt.callback) opt.callback(rep);
  }
  res.seconds = since(t0);
  return res;
}

}  // namespace weft::sim
