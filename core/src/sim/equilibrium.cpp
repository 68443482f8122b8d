// Newton equilibrium solver; see equilibrium.hpp for the method and reference-notes §5.
#include "weft/sim/equilibrium.hpp"

#include "sparse_ldlt.hpp"
#include "supernodal_llt.hpp"

#include <cholmod.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

namespace weft::sim {

namespace {
int cholmodOrdering(SparseOrdering o) {
  switch (o) {
    case SparseOrdering::Amd: return CHOLMOD_AMD;
    case SparseOrdering::Metis: return CHOLMOD_METIS;
    case SparseOrdering::Nesdis: return CHOLMOD_NESDIS;
    default: return CHOLMOD_AMD;
  }
}

}  // namespace

struct SymmetricSolver::Impl {
  using SpMat = Eigen::SparseMatrix<double>;
  // CHOLMOD (supernodal LL^T or simplicial LDL^T), driven through its C interface so that the
  // ordering is chosen by us, the symbolic analysis runs once per pattern and a failed (indefinite)
  // supernodal factorisation stops at the first non-positive pivot block.
  cholmod_common cm;
  cholmod_factor* L = nullptr;
  cholmod_dense* X = nullptr;  // solve workspace (cholmod_solve2)
  cholmod_dense* Y = nullptr;
  cholmod_dense* E = nullptr;
  // Sparse LDL^T (SparseLdlt) on the permuted matrix, permuted once per pattern: the fill-reducing
  // ordering followed by a postorder of its elimination tree (same fill and work), the permuted
  // upper triangle formed as Eigen's SimplicialCholeskyBase does, then refilled by a value gather
  // on every factorisation.
  SparseLdlt ldlt;
  // Supernodal LL^T (SupernodalLlt) on the same permuted pattern; it reads H's values directly
  // (its entry map composed with the gather), so Hp only serves the analysis.
  SupernodalLlt sn;
  int threads = 1;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P, Pinv;
  SpMat Hp;
  std::vector<int> gather;  // Hp value k = H value gather[k]
  bool analysed = false;
  Impl() { cholmod_start(&cm); cm.print = 0; }  // the core never prints; failures are return values
  ~Impl() {
    if (L) cholmod_free_factor(&L, &cm);
    cholmod_free_dense(&X, &cm);
    cholmod_free_dense(&Y, &cm);
    cholmod_free_dense(&E, &cm);
    cholmod_finish(&cm);
  }
  static cholmod_sparse view(const SpMat& H) {
    cholmod_sparse A{};
    A.nrow = A.ncol = size_t(H.rows());
    A.nzmax = size_t(H.nonZeros());
    A.p = const_cast<int*>(H.outerIndexPtr());
    A.i = const_cast<int*>(H.innerIndexPtr());
    A.x = const_cast<double*>(H.valuePtr());
    A.stype = 1;  // upper triangle stored
    A.itype = CHOLMOD_INT;
    A.xtype = CHOLMOD_REAL;
    A.dtype = CHOLMOD_DOUBLE;
    A.sorted = 1;
    A.packed = 1;
    return A;
  }
};

SymmetricSolver::SymmetricSolver(LinearSolverKind kind, SparseOrdering ordering)
    : m_kind(kind), m_ordering(ordering), m_impl(std::make_unique<Impl>()) {
  if (m_kind == LinearSolverKind::Auto) m_kind = LinearSolverKind::Cholmod;
}
SymmetricSolver::~SymmetricSolver() = default;

bool SymmetricSolver::factorize(const Eigen::SparseMatrix<double>& H) {
  Impl& I = *m_impl;
  if (m_kind == LinearSolverKind::Cholmod || m_kind == LinearSolverKind::CholmodSimplicial) {
    cholmod_sparse A = Impl::view(H);
    if (!I.analysed) {
      I.cm.nmethods = 1;
      I.cm.method[0].ordering = cholmodOrdering(m_ordering == SparseOrdering::Default ? SparseOrdering::Metis : m_ordering);
      I.cm.postorder = 1;
      I.cm.supernodal = m_kind == LinearSolverKind::Cholmod ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
      I.cm.final_ll = 0;
      I.L = cholmod_analyze(&A, &I.cm);
      if (!I.L) return false;
      I.analysed = true;
    }
    cholmod_factorize(&A, I.L, &I.cm);
    if (I.cm.status != CHOLMOD_OK || I.L->minor < I.L->n) return false;
    if (m_kind == LinearSolverKind::CholmodSimplicial) {
      // simplicial LDL^T does not stop on negative pivots: check D
      const int* Lp = static_cast<const int*>(I.L->p);
      const double* Lx = static_cast<const double*>(I.L->x);
      for (size_t j = 0; j < I.L->n; ++j)
        if (!(Lx[Lp[j]] > 0)) return false;
    }
    return true;
  }
  if (!I.analysed) {
    if (m_ordering == SparseOrdering::Default || m_ordering == SparseOrdering::Amd) {
      Impl::SpMat C;
      C = H.selfadjointView<Eigen::Upper>();
      Eigen::AMDOrdering<int> amd;
      amd(C, I.Pinv);
    } else {
      // the fill-reducing ordering CHOLMOD computes (METIS / NESDIS), used by the Eigen factorisation
      cholmod_sparse A = Impl::view(H);
      I.cm.nmethods = 1;
      I.cm.method[0].ordering = cholmodOrdering(m_ordering);
      I.cm.postorder = 1;
      I.cm.supernodal = CHOLMOD_SIMPLICIAL;
      cholmod_factor* Ls = cholmod_analyze(&A, &I.cm);
      if (!Ls) return false;
      I.Pinv.resize(int(H.rows()));
      const int* perm = static_cast<const int*>(Ls->Perm);
      for (Eigen::Index k = 0; k < H.rows(); ++k) I.Pinv.indices()[k] = perm[k];
      cholmod_free_factor(&Ls, &I.cm);
    }
    I.P = I.Pinv.inverse();
    Impl::SpMat idx = H;
    for (Eigen::Index k = 0; k < idx.nonZeros(); ++k) idx.valuePtr()[k] = double(k);
    auto permuted = [&] {
      I.Hp.resize(H.rows(), H.cols());
      I.Hp.selfadjointView<Eigen::Upper>() = idx.selfadjointView<Eigen::Upper>().twistedBy(I.P);
      I.Hp.makeCompressed();
    };
    permuted();
    {
      // postorder the elimination tree: old permuted index post[j] becomes j
      const std::vector<int> post = SparseLdlt::postorder(I.Hp);
      std::vector<int> q(post.size());
      for (size_t j = 0; j < post.size(); ++j) q[post[j]] = int(j);
      for (Eigen::Index k = 0; k < H.rows(); ++k) I.P.indices()[k] = q[I.P.indices()[k]];
      I.Pinv = I.P.inverse();
      permuted();
    }
    I.gather.resize(I.Hp.nonZeros());
    for (Eigen::Index k = 0; k < I.Hp.nonZeros(); ++k) I.gather[k] = int(I.Hp.valuePtr()[k]);
    if (m_kind == LinearSolverKind::Supernodal) I.sn.analyze(I.Hp, I.threads, 32, &I.gather);
    else I.ldlt.analyze(I.Hp, I.threads);
    I.analysed = true;
  }
  if (m_kind == LinearSolverKind::Supernodal) return I.sn.factorize(H.valuePtr());
  for (size_t k = 0; k < I.gather.size(); ++k) I.Hp.valuePtr()[k] = H.valuePtr()[I.gather[k]];
  return I.ldlt.factorize(I.Hp);
}

Eigen::VectorXd SymmetricSolver::solve(const Eigen::VectorXd& b) const {
  Impl& I = *m_impl;
  if (m_kind == LinearSolverKind::Cholmod || m_kind == LinearSolverKind::CholmodSimplicial) {
    cholmod_dense B{};
    B.nrow = size_t(b.size());
    B.ncol = 1;
    B.nzmax = B.nrow;
    B.d = B.nrow;
    B.x = const_cast<double*>(b.data());
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    cholmod_solve2(CHOLMOD_A, I.L, &B, nullptr, &I.X, nullptr, &I.Y, &I.E, &I.cm);
    Eigen::VectorXd x(b.size());
    if (!I.X) return Eigen::VectorXd::Constant(b.size(), std::numeric_limits<double>::quiet_NaN());
    std::copy_n(static_cast<const double*>(I.X->x), b.size(), x.data());
    return x;
  }
  Eigen::VectorXd pb = I.P * b;
  if (m_kind == LinearSolverKind::Supernodal) I.sn.solveInPlace(pb.data());
  else I.ldlt.solveInPlace(pb.data());
  return I.Pinv * pb;
}

void SymmetricSolver::setThreads(int threads) { m_impl->threads = std::max(1, threads); }

int SymmetricSolver::denseTailSize() const {
  if (!m_impl->analysed) return 0;
  if (m_kind == LinearSolverKind::Supernodal) return m_impl->sn.denseTailSize();
  return m_kind == LinearSolverKind::SimplicialLDLT ? m_impl->ldlt.denseTailSize() : 0;
}

double SymmetricSolver::factorFlops() const {
  if (!m_impl->analysed) return 0.0;
  if (m_kind == LinearSolverKind::Supernodal) return m_impl->sn.flops();
  return m_kind == LinearSolverKind::SimplicialLDLT ? m_impl->ldlt.flops() : 0.0;
}

size_t SymmetricSolver::factorNonZeros() const {
  const Impl& I = *m_impl;
  if (m_kind == LinearSolverKind::SimplicialLDLT || m_kind == LinearSolverKind::Supernodal) {
    if (!I.analysed) return 0;
    return m_kind == LinearSolverKind::Supernodal ? I.sn.nonZeros() : I.ldlt.nonZeros();
  }
  if (!I.L) return 0;
  if (I.L->is_super) {
    // supernodal: sum over supernodes of (rows x columns) in the lower trapezoid
    size_t nz = 0;
    const int* super = static_cast<const int*>(I.L->super);
    const int* pi = static_cast<const int*>(I.L->pi);
    for (size_t s = 0; s < I.L->nsuper; ++s) {
      const size_t nc = size_t(super[s + 1] - super[s]), nr = size_t(pi[s + 1] - pi[s]);
      nz += nc * nr - nc * (nc - 1) / 2;
    }
    return nz;
  }
  const int* Lnz = static_cast<const int*>(I.L->nz);
  size_t nz = 0;
  for (size_t j = 0; j < I.L->n; ++j) nz += size_t(Lnz[j]);
  return nz;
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
// The analysed solver of the last solve on this thread, reused by the next solve when its Hessian
// pattern and solver settings are the same (stage II, the flip and edit loops and the design
// pipeline solve one topology many times; the ordering and the symbolic analysis then run once).
// The analysis depends only on the pattern, so a reused solver gives the same factors bit for bit.
struct SolverCache {
  LinearSolverKind kind = LinearSolverKind::Auto;
  SparseOrdering ordering = SparseOrdering::Default;
  int threads = 0;
  std::vector<int> outer, inner;
  std::unique_ptr<SymmetricSolver> solver;
};
thread_local SolverCache t_solverCache;

std::unique_ptr<SymmetricSolver> acquireSolver(LinearSolverKind kind, SparseOrdering ordering, int threads,
                                               const Eigen::SparseMatrix<double>& H, bool reuse, bool& reused) {
  SolverCache& c = t_solverCache;
  const int n = int(H.cols()), nnz = int(H.nonZeros());
  reused = reuse && c.solver && c.kind == kind && c.ordering == ordering && c.threads == threads &&
           int(c.outer.size()) == n + 1 && int(c.inner.size()) == nnz &&
           std::equal(c.outer.begin(), c.outer.end(), H.outerIndexPtr()) &&
           std::equal(c.inner.begin(), c.inner.end(), H.innerIndexPtr());
  if (reused) return std::move(c.solver);
  c.solver.reset();
  auto s = std::make_unique<SymmetricSolver>(kind, ordering);
  s->setThreads(threads);
  return s;
}

void keepSolver(std::unique_ptr<SymmetricSolver> s, LinearSolverKind kind, SparseOrdering ordering, int threads,
                const Eigen::SparseMatrix<double>& H, bool reused) {
  SolverCache& c = t_solverCache;
  if (!reused) {
    c.kind = kind;
    c.ordering = ordering;
    c.threads = threads;
    c.outer.assign(H.outerIndexPtr(), H.outerIndexPtr() + H.cols() + 1);
    c.inner.assign(H.innerIndexPtr(), H.innerIndexPtr() + H.nonZeros());
  }
  c.solver = std::move(s);
}
}  // namespace

EquilibriumResult solveEquilibrium(WeaveModel& model, const EquilibriumOptions& opt) {
  const auto t0 = Clock::now();
  EquilibriumResult res;
  const int N = model.numSimDofs();
  LinearSolverKind kind = opt.solver;
  if (kind == LinearSolverKind::Auto)
    kind = N >= opt.autoCholmodMinSize ? LinearSolverKind::Cholmod : LinearSolverKind::Supernodal;
  res.solver = kind == LinearSolverKind::Cholmod             ? "cholmod"
               : kind == LinearSolverKind::CholmodSimplicial ? "cholmod_simplicial"
               : kind == LinearSolverKind::Supernodal        ? "supernodal_llt"
                                                             : "simplicial_ldlt";
  // the sparse solver, taken from this thread's cache at the first factorisation (same pattern)
  std::unique_ptr<SymmetricSolver> solverPtr;
  bool solverReused = false;
  if (t_solverCache.solver && int(t_solverCache.outer.size()) != N + 1) t_solverCache.solver.reset();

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

  double acceptedEnergy = std::numeric_limits<double>::quiet_NaN();
  int shiftedRun = 0;  // consecutive iterations with a shifted Hessian
  for (int it = 0;; ++it) {
    const auto tu = Clock::now();
    model.updateSourceFrames();
    Eigen::VectorXd x = model.getDoFs();
    // the energy of the accepted trial point (updateSourceFrames keeps the energy); computed only
    // at the start
    const double E = std::isfinite(acceptedEnergy) ? acceptedEnergy : model.energy();
    res.frameSeconds += since(tu);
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
    if (std::find(frozen.begin(), frozen.end(), char(1)) != frozen.end())
      for (int c = 0; c < N; ++c)
        for (int k = H.outerIndexPtr()[c]; k < H.outerIndexPtr()[c + 1]; ++k) {
          const int r = H.innerIndexPtr()[k];
          if (frozen[r] || frozen[c]) H.valuePtr()[k] = (r == c) ? 1.0 : 0.0;
        }
    if (M.size() == 0) M = model.lumpedMassDiagonal();  // the metric, once per solve
    const double tr = H.diagonal().sum();
    if (normH == 0 || std::abs(tr - traceH) > 0.5 * std::abs(traceH)) {
      const auto tn = Clock::now();
      normH = spectralNormEstimate(H);
      traceH = tr;
      res.normSeconds += since(tn);
    }
    if (normM == 0) normM = M.maxCoeff();
    const double scale = normH / normM;
    // factorise, shifting by tau * scale * M until positive definite
    const auto tf = Clock::now();
    double tau = 0;
    Eigen::VectorXd base(N);
    for (int c = 0; c < N; ++c) base[c] = H.valuePtr()[diagSlot[c]];
    bool ok = false;
    // After a shifted iteration the unshifted Hessian is usually still indefinite (regular_torus_1:
    // in 85 of 98 iterations), so that attempt is made only every probeUnshiftedEvery-th
    // consecutive shifted iteration, or never while the decayed shift exceeds skipUnshiftedAbove.
    if (lastIndefinite && (betaShift > opt.skipUnshiftedAbove || shiftedRun % std::max(1, opt.probeUnshiftedEvery) != 0)) {
      tau = betaShift;
      for (int c = 0; c < N; ++c) H.valuePtr()[diagSlot[c]] = base[c] + (frozen[c] ? 0.0 : tau * scale * M[c]);
    }
    if (!solverPtr)
      solverPtr = acquireSolver(kind, opt.ordering, opt.factorizationThreads, H, opt.reuseAnalysis, solverReused);
    SymmetricSolver& solver = *solverPtr;
    ok = solver.factorize(H);
    ++rep.factorizations;
    while (!ok) {
      tau = std::max(4 * tau, betaShift);
      if (tau > 1e80) break;
      for (int c = 0; c < N; ++c) H.valuePtr()[diagSlot[c]] = base[c] + (frozen[c] ? 0.0 : tau * scale * M[c]);
      ok = solver.factorize(H);
      ++rep.factorizations;
    }
    res.factorSeconds += since(tf);
    if (res.factorNonZeros == 0) res.factorNonZeros = solver.factorNonZeros();
    res.factorizations += rep.factorizations;
    res.failedFactorizations += rep.factorizations - (ok ? 1 : 0);
    if (!ok) {
      res.status = "Hessian modification failed";
      break;
    }
    lastIndefinite = tau > 0;
    shiftedRun = lastIndefinite ? shiftedRun + 1 : 0;
    if (tau > 0) betaShift = std::max(tau / opt.shiftDecrease, std::min(opt.beta, 1e-10));
    rep.shift = tau;
    const auto ts = Clock::now();
    Eigen::VectorXd d = solver.solve(-gf);
    res.solveSeconds += since(ts);
    for (int i = 0; i < N; ++i)
      if (frozen[i]) d[i] = 0;
    if (!d.allFinite() || gf.dot(d) >= 0) d = -gf.cwiseQuotient(M);  // safeguard
    // projected backtracking line search
    auto project = [&](const Eigen::VectorXd& y) {
      Eigen::VectorXd z = y;
      for (int i = 0; i < N; ++i) z[i] = std::max(z[i], lower[i]);
      return z;
    };
    const auto tl = Clock::now();
    const double roundOff = 16 * std::numeric_limits<double>::epsilon() * std::abs(E);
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
        ++rep.energyEvaluations;
        // Armijo, with a round-off allowance of a few ulps of E: near convergence the predicted
        // decrease falls below the accuracy of the energy sum and an exact test rejects good steps
        if (std::isfinite(Et) && Et <= E + opt.armijo * g.dot(xt - x) + roundOff) {
          accepted = true;
          acceptedEnergy = Et;
          break;
        }
        alpha *= 0.5;
      }
    }
    res.lineSearchSeconds += since(tl);
    res.energyEvaluations += rep.energyEvaluations;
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
  if (solverPtr && opt.reuseAnalysis)
    keepSolver(std::move(solverPtr), kind, opt.ordering, opt.factorizationThreads, H, solverReused);
  res.analysisReused = solverReused;
  res.seconds = since(t0);
  return res;
}

}  // namespace weft::sim
