// Supernodal sparse Cholesky LL^T for the Newton solver (internal to weft_core; see docs/sim.md
// §6.1). Input, as for SparseLdlt: the upper triangle of an already permuted matrix (column k
// holds rows i <= k, sorted, compressed) whose elimination tree is postordered (SymmetricSolver
// does both once per pattern).
//
// Left-looking supernodal algorithm: the columns are grouped into fundamental supernodes
// (consecutive columns of L with the same structure below the diagonal block; on the weave
// Hessians the 4 DoFs of a rod vertex form one, the crossing separators larger ones), and the
// trailing columns where L is nearly dense (the top separators of the ordering, chosen as in
// SparseLdlt) form one dense supernode. Each supernode is a dense column-major panel (its rows x
// its columns). A panel is A's columns, minus the updates L_K(rows, :) L_K(cols, :)^T of the
// descendant supernodes K that reach it (a list computed once per pattern), then factored densely
// (Cholesky of the diagonal block, triangular solve for the rows below). Small updates run in
// hand loops that sum over K's columns in registers before one indexed scatter; large ones, and
// the dense factorisation of large panels, go through Eigen's blocked GEMM / LLT / TRSM.
// The factorisation stops at the first diagonal pivot that is not > 0 (reported as failure):
// in exact arithmetic that is the same verdict as LDL^T's pivots. Independent subtrees of the
// supernodal elimination tree can run in parallel on `threads` TBB threads; each panel is computed
// with a fixed operation order, so the factor does not depend on the thread count or schedule.
#pragma once
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

namespace weft::sim {

class SupernodalLlt {
 public:
  SupernodalLlt();
  ~SupernodalLlt();
  // Symbolic analysis of the pattern of A (see the file comment for the input form).
  // minTail: the smallest trailing block worth treating as one dense supernode (0: none).
  // valueIndex (optional, one per entry of A): factorize(values) reads A's entry p from
  // values[valueIndex[p]], so a caller holding the unpermuted matrix need not gather A's values.
  void analyze(const Eigen::SparseMatrix<double>& A, int threads, int minTail = 32,
               const std::vector<int>* valueIndex = nullptr);
  // Numeric factorisation (same pattern): values = A.valuePtr(), or the array valueIndex refers to.
  // False, with an unusable factor, if a pivot is not > 0.
  bool factorize(const double* values);
  bool factorize(const Eigen::SparseMatrix<double>& A) { return factorize(A.valuePtr()); }
  // x <- (L L^T)^-1 x
  void solveInPlace(double* x) const;
  // entries of L (lower trapezoids of the panels, explicit zeros of the dense tail included)
  size_t nonZeros() const { return m_nnz; }
  int denseTailSize() const { return m_T; }
  int supernodes() const { return int(m_super.size()) - 1; }
  // columns of the widest supernode (>= 12: Eigen's blocked kernels are used)
  int maxColumns() const;
  // multiply-adds of one factorisation (from the symbolic structure)
  double flops() const { return m_flops; }

 private:
  struct Update {
    int k, p1, p2;  // descendant supernode, its row positions [p1, p2) inside this one's columns
  };
  struct Work;
  bool factorSuper(int s, const double* Ax, Work& w);

  int m_n = 0, m_T = 0, m_threads = 1;
  size_t m_nnz = 0;
  double m_flops = 0;
  std::vector<int> m_super;            // supernode s has columns [m_super[s], m_super[s+1])
  std::vector<int> m_rowPtr, m_rows;   // rows of s: m_rows[m_rowPtr[s] .. m_rowPtr[s+1]) (own columns first)
  std::vector<size_t> m_off;           // panel of s at m_Lx[m_off[s]], column-major, ld = its row count
  std::vector<int> m_updPtr;           // updates into s: m_upd[m_updPtr[s] .. m_updPtr[s+1])
  std::vector<Update> m_upd;
  std::vector<int> m_aPtr, m_aSrc;     // A entries of s: m_Lx[m_off[s] + m_aDst[e]] = Ax[m_aSrc[e]]
  std::vector<int> m_aDst;
  std::vector<double> m_Lx;
  std::vector<int> m_sparent;          // supernodal elimination tree
  struct Sched;
  std::unique_ptr<Sched> m_sched;
  std::unique_ptr<Work> m_work;        // serial workspace
};

}  // namespace weft::sim
