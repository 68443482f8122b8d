// Sparse LDL^T of a symmetric matrix for the Newton solver (internal to weft_core; see
// docs/sim.md §6). Input: the upper triangle of an already permuted matrix (column k holds rows
// i <= k, sorted, compressed), whose elimination tree is postordered (SymmetricSolver does both
// once per pattern). The factorisation is the up-looking algorithm of Davis' LDL / Eigen's
// SimplicialLDLT with three changes:
//  - the row patterns of L (the elimination-tree walks) are computed once per pattern;
//  - it stops at the first pivot that is not positive (the Newton solver only needs to know that
//    the matrix is not positive definite) and reports it;
//  - the trailing block of rows where L is nearly dense (the top separators of the ordering; about
//    40% of the work on the reference weaves) is factored as a dense Schur complement: its rows'
//    couplings to the leading columns are computed independently per row, the Schur complement
//    S = A22 - L21 D1 L21^T row by row, then a dense up-looking LDL^T of S. The leading rows are
//    factored subtree by subtree of the elimination tree; independent subtrees and the trailing
//    rows run in parallel on `threads` TBB threads.
// Every row is computed with a fixed operation order, so the factor does not depend on the thread
// count or the schedule; it equals Eigen's SimplicialLDLT factor of the same matrix up to
// round-off (the trailing block sums in another order).
#pragma once
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

namespace weft::sim {

class SparseLdlt {
 public:
  SparseLdlt();
  ~SparseLdlt();
  // Symbolic analysis of the pattern of A (see the file comment for the input form).
  // minTail: the smallest trailing block worth factoring densely (0 disables the dense block).
  void analyze(const Eigen::SparseMatrix<double>& A, int threads, int minTail = 32);
  // Numeric factorisation of A (same pattern). False, with an unusable factor, if a pivot is not > 0.
  bool factorize(const Eigen::SparseMatrix<double>& A);
  // x <- (L D L^T)^-1 x
  void solveInPlace(double* x) const;
  size_t nonZeros() const { return m_Lx.size(); }
  int denseTailSize() const { return m_T; }
  // multiply-adds of one factorisation (from the symbolic structure)
  double flops() const { return m_flops; }

  // Etree postorder of the upper-triangle pattern A: post[j] = the old index of the j-th node.
  static std::vector<int> postorder(const Eigen::SparseMatrix<double>& A);

 private:
  struct Sched;
  bool factorRow(int k, const int* Ap, const int* Ai, const double* Ax, double* y);
  void tailCouplings(int k, const int* Ap, const int* Ai, const double* Ax, double* y);
  void tailSchurRow(int k);
  bool denseTail();

  int m_n = 0, m_n0 = 0, m_T = 0, m_threads = 1;
  double m_flops = 0;
  std::vector<int> m_parent, m_Lp, m_Li, m_rowPtr, m_rowCol, m_rowDest;
  std::vector<int> m_cut;        // per column: end of its entries in rows < n0
  std::vector<int> m_tailDest;   // per trailing-block entry of L (column >= n0): dense index
  std::vector<double> m_Lx, m_D, m_Dinv, m_y, m_S, m_W;
  std::unique_ptr<Sched> m_sched;
};

}  // namespace weft::sim
