// Newton equilibrium solver for a WeaveModel (reference-notes §5): exact Hessian, modified by a
// multiple of the lumped mass metric when it is not positive definite (Nocedal & Wright's
// "Cholesky with added multiple", scaled by ||H||/||M||), a backtracking Armijo line search with
// projection onto bound constraints (terminal-edge lengths >= factor x initial minimum edge rest
// length), fixed variables, and a per-iteration convergence report. The sparse factorisation is
// CHOLMOD (supernodal), our supernodal LL^T (core/src/sim/supernodal_llt.hpp) or up-looking LDL^T
// (core/src/sim/sparse_ldlt.hpp) behind one small class; the symbolic analysis
// runs once per solve (the Hessian pattern is fixed per topology; fixed/active variables keep the
// pattern by becoming identity rows). A solve that does not converge says so; x is never NaN.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "weft/sim/weave_model.hpp"

namespace weft::sim {

// Cholmod: CHOLMOD supernodal LL^T; CholmodSimplicial: CHOLMOD simplicial LDL^T; SimplicialLDLT:
// our up-looking LDL^T (Eigen's algorithm, with a dense trailing block and subtree parallelism;
// core/src/sim/sparse_ldlt.hpp); Supernodal: our left-looking supernodal LL^T with small dense
// kernels and a dense trailing supernode (core/src/sim/supernodal_llt.hpp; same AMD ordering and
// fill as SimplicialLDLT, less factorisation time: docs/sim.md §6.1, §8). Auto picks by size
// (EquilibriumOptions::autoCholmodMinSize): Supernodal below, CHOLMOD at or above.
enum class LinearSolverKind { Auto, Cholmod, SimplicialLDLT, CholmodSimplicial, Supernodal };
// Fill-reducing ordering, computed once per pattern. Default: METIS for CHOLMOD, Eigen's AMD for
// SimplicialLDLT (METIS/NESDIS orderings for it come from CHOLMOD's analysis).
enum class SparseOrdering { Default, Amd, Metis, Nesdis };

struct EquilibriumIteration {
  int iteration = 0;
  double energy = 0;
  double gradientNorm = 0;  // of the free variables, before the step
  double stepLength = 0;    // line-search alpha accepted (0 if none)
  double seconds = 0;       // since the start of the solve
  double shift = 0;         // tau used (0 = Hessian was positive definite)
  int factorizations = 0;   // numeric factorisations this iteration (1 + failed shift attempts)
  int energyEvaluations = 0;  // line-search trial energies this iteration
};

struct EquilibriumOptions {
  double gradientTolerance = 1e-8;  // on ||g_free||_2 (the authors' standalone setting)
  int maxIterations = 200;
  double beta = 1e-8;               // initial relative shift for indefinite Hessians
  // After a shifted iteration the next starts from tau / shiftDecrease (the authors: 2).
  double shiftDecrease = 2;
  // After an indefinite iteration whose decayed shift is still above this, the next iteration
  // starts at that shift instead of first trying the unshifted Hessian (1e300 = always try it,
  // the authors' scheme). Rule: after a shifted iteration the unshifted attempt mostly fails, so
  // skip it while the shift is large; 1e-7 gave the fewest factorisations for the same minima
  // (docs/sim.md §6 table; weft bench equilibrium --skip-unshifted-above, factorizations).
  double skipUnshiftedAbove = 1e-7;
  // Alternatively, in a run of shifted iterations try the unshifted Hessian first in every k-th
  // (1 = every iteration). k = 2 saved fewer factorisations than the threshold above (weft bench
  // equilibrium --probe-unshifted-every).
  int probeUnshiftedEvery = 1;
  double armijo = 1e-2;             // c1
  int maxBacktracks = 25;
  int gradientFallbackSteps = 3;
  bool boundTerminalLengths = true;
  double lengthBoundFactor = 0.01;  // lenA/lenB >= factor * model.initialMinRestLength()
  std::vector<int> fixedVariables;  // x indices held at their current values
  LinearSolverKind solver = LinearSolverKind::Auto;
  SparseOrdering ordering = SparseOrdering::Default;
  // Auto: CHOLMOD (supernodal) at or above this many DoFs, else our supernodal LL^T (AMD). Rule:
  // our factorisations beat CHOLMOD at every reference size (up to the Klein bottle's 79k DoFs:
  // less fill, faster), so the cut-over sits above the largest measured model; rerun weft bench
  // equilibrium --solver S before moving it (docs/sim.md §6, §8).
  int autoCholmodMinSize = 200000;
  // Threads of the LDL^T / supernodal LL^T factorisation (subtrees of the elimination tree in
  // parallel; the factor is the same for any count). 1 by default: 2 threads gave no consistent
  // gain on two shared cores (a preempted partner thread stalls every join) and add CPU time;
  // judge with weft bench equilibrium --factor-threads 2 on an idle machine (docs/sim.md §8).
  int factorizationThreads = 1;
  // Reuse the ordering and symbolic analysis of the previous solve on this thread when the Hessian
  // pattern and the solver settings are the same (the factors are the same bit for bit; the
  // analysed solver of the last solve stays alive per thread, its memory included, until a solve
  // with another pattern replaces it). false: analyse afresh and keep nothing.
  bool reuseAnalysis = true;
  std::function<void(const EquilibriumIteration&)> callback;  // optional, per iteration
};

struct EquilibriumResult {
  bool converged = false;
  std::string status;  // "converged", "iteration limit", "line search failed", ...
  int iterations = 0;
  double energy = 0, gradientNorm = 0, seconds = 0;
  std::string solver;  // "cholmod", "cholmod_simplicial", "supernodal_llt" or "simplicial_ldlt"
  // wall seconds inside the solve: gradient+Hessian assembly, numeric factorisations (all shift
  // attempts), triangular solves, line search (setDoFs + energy), source-frame updates, ||H|| estimates
  double factorSeconds = 0, assemblySeconds = 0, solveSeconds = 0, lineSearchSeconds = 0;
  double frameSeconds = 0, normSeconds = 0;
  int factorizations = 0, failedFactorizations = 0, energyEvaluations = 0;
  size_t factorNonZeros = 0;  // entries of the Cholesky factor (fill of the ordering)
  bool analysisReused = false;  // the previous solve's ordering and symbolic analysis were reused
  std::vector<EquilibriumIteration> history;
};

// Sparse symmetric factorisation behind one interface (no header mentions CHOLMOD).
class SymmetricSolver {
 public:
  explicit SymmetricSolver(LinearSolverKind kind, SparseOrdering ordering = SparseOrdering::Default);
  ~SymmetricSolver();
  // H: upper triangle. The first call analyses the pattern; later calls must keep it.
  // Returns false if H is not (numerically) positive definite.
  bool factorize(const Eigen::SparseMatrix<double>& H);
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
  LinearSolverKind kind() const { return m_kind; }
  // Threads of the SimplicialLDLT / Supernodal factorisation (1 = serial, the default); set before the first
  // factorize. The factor does not depend on it.
  void setThreads(int threads);
  // SimplicialLDLT / Supernodal: rows of the trailing block factored densely (0 before the analysis).
  int denseTailSize() const;
  // Entries of the factor L after the analysis (0 before; supernodal: the stored trapezoids).
  size_t factorNonZeros() const;
  // SimplicialLDLT / Supernodal: multiply-adds of one full factorisation (from the symbolic structure; 0 before
  // the analysis and for CHOLMOD).
  double factorFlops() const;

 private:
  struct Impl;
  LinearSolverKind m_kind;
  SparseOrdering m_ordering;
  std::unique_ptr<Impl> m_impl;
};

// Minimises model.energy() over x from the current state; leaves the model at the result.
EquilibriumResult solveEquilibrium(WeaveModel& model, const EquilibriumOptions& options = {});

}  // namespace weft::sim
