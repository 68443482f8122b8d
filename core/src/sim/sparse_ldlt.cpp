// Sparse LDL^T with a dense trailing block and subtree parallelism; see sparse_ldlt.hpp.
#include "sparse_ldlt.hpp"

#include "sparse_common.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <atomic>
#include <functional>
#include <numeric>

namespace weft::sim {

namespace {
std::vector<int> etree(const Eigen::SparseMatrix<double>& A) {
  return ::weft::sim::etree(A.outerIndexPtr(), A.innerIndexPtr(), int(A.rows()));
}
}  // namespace

// Task tree over the leading rows: a task first runs its kids (in parallel), then its own serial
// range [lo, hi] (a whole small subtree, postordered so contiguous), then its rows (a path of
// the elimination tree, increasing).
struct SparseLdlt::Sched {
  using Task = EtreeTask;  // path = rows
  std::vector<Task> tasks;
  int root = -1;
  std::unique_ptr<tbb::task_arena> arena;
  std::unique_ptr<tbb::enumerable_thread_specific<std::vector<double>>> ys;
  std::atomic<bool> failed{false};
};

SparseLdlt::SparseLdlt() : m_sched(std::make_unique<Sched>()) {}
SparseLdlt::~SparseLdlt() = default;

std::vector<int> SparseLdlt::postorder(const Eigen::SparseMatrix<double>& A) {
  const int n = int(A.rows());
  const std::vector<int> parent = etree(A);
  std::vector<int> head(n, -1), next(n, -1), stack;
  for (int j = n - 1; j >= 0; --j)  // children lists in increasing order
    if (parent[j] != -1) {
      next[j] = head[parent[j]];
      head[parent[j]] = j;
    }
  std::vector<int> post;
  post.reserve(n);
  for (int j = 0; j < n; ++j) {
    if (parent[j] != -1) continue;
    stack.push_back(j);
    while (!stack.empty()) {
      const int p = stack.back();
      const int i = head[p];
      if (i == -1) {
        stack.pop_back();
        post.push_back(p);
      } else {
        head[p] = next[i];
        stack.push_back(i);
      }
    }
  }
  return post;
}

void SparseLdlt::analyze(const Eigen::SparseMatrix<double>& A, int threads, int minTail) {
  const int n = int(A.rows());
  m_n = n;
  m_threads = std::max(1, threads);
  m_parent = etree(A);
  const std::vector<int>& parent = m_parent;
  const int* Ap = A.outerIndexPtr();
  const int* Ai = A.innerIndexPtr();
  // column counts of L
  std::vector<int> cnt(n, 0), tags(n, -1);
  for (int k = 0; k < n; ++k) {
    tags[k] = k;
    for (int p = Ap[k]; p < Ap[k + 1]; ++p)
      for (int i = Ai[p]; i < k && tags[i] != k; i = parent[i]) {
        ++cnt[i];
        tags[i] = k;
      }
  }
  m_Lp.assign(n + 1, 0);
  for (int k = 0; k < n; ++k) m_Lp[k + 1] = m_Lp[k] + cnt[k];
  m_Li.assign(m_Lp[n], 0);
  m_Lx.assign(m_Lp[n], 0.0);
  // row patterns in the topological order of the numeric sweep, and where each entry goes
  m_rowPtr.assign(n + 1, 0);
  m_rowCol.clear();
  m_rowDest.clear();
  m_rowCol.reserve(m_Lp[n]);
  m_rowDest.reserve(m_Lp[n]);
  std::vector<int> pattern(n), fill(n, 0);
  std::fill(tags.begin(), tags.end(), -1);
  for (int k = 0; k < n; ++k) {
    int top = n;
    tags[k] = k;
    for (int p = Ap[k]; p < Ap[k + 1]; ++p) {
      int i = Ai[p];
      if (i > k) continue;
      int len = 0;
      for (; tags[i] != k; i = parent[i]) {
        pattern[len++] = i;
        tags[i] = k;
      }
      while (len > 0) pattern[--top] = pattern[--len];
    }
    for (; top < n; ++top) {
      const int i = pattern[top];
      const int dest = m_Lp[i] + fill[i]++;
      m_Li[dest] = k;
      m_rowCol.push_back(i);
      m_rowDest.push_back(dest);
    }
    m_rowPtr[k + 1] = int(m_rowCol.size());
  }
  m_y.assign(n, 0.0);
  m_D.assign(n, 0.0);
  m_Dinv.assign(n, 0.0);
  // work per row (multiply-adds of the up-looking sweep)
  std::vector<double> fl(n, 0.0);
  for (int k = 0; k < n; ++k)
    for (int q = m_rowPtr[k]; q < m_rowPtr[k + 1]; ++q) fl[k] += double(m_rowDest[q] - m_Lp[m_rowCol[q]]) + 1;
  const double total = std::accumulate(fl.begin(), fl.end(), 0.0);
  m_flops = total;

  // the dense trailing block: the largest T whose block of L is at least 90% full (so the dense
  // factorisation does hardly more work than the sparse one) and costs at most a quarter of the
  // total. regular_torus_1 (AMD): T = 224, 37% of the work in the trailing rows' sparse couplings,
  // 12% in the dense block, 63% in the leading rows (critical path of their subtree schedule 43%).
  m_T = 0;
  if (minTail > 0 && n >= minTail) {
    double inside = 0;
    for (int T = 1; T <= std::min(n, 2048); ++T) {
      inside += cnt[n - T];
      const double dens = T > 1 ? inside / (0.5 * double(T) * (T - 1)) : 1.0;
      if (T >= minTail && dens >= 0.9 && double(T) * T * T / 6 <= 0.25 * total) m_T = T;
    }
  }
  const int T = m_T;
  const int n0 = n - T;
  m_n0 = n0;
  m_cut.assign(n, 0);
  for (int i = 0; i < n; ++i)
    m_cut[i] = int(std::lower_bound(m_Li.begin() + m_Lp[i], m_Li.begin() + m_Lp[i + 1], n0) - m_Li.begin());
  m_tailDest.clear();
  for (int j = n0; j < n; ++j)
    for (int p = m_Lp[j]; p < m_Lp[j + 1]; ++p) m_tailDest.push_back((m_Li[p] - n0) * T + (j - n0));
  m_S.assign(size_t(T) * T, 0.0);
  m_W.assign(size_t(m_rowPtr[n] - m_rowPtr[n0]) + size_t(T), 0.0);
  if (T > 0) m_flops += double(T) * T * T / 6;

  // task tree over the leading rows
  Sched& sc = *m_sched;
  sc.tasks.clear();
  sc.root = -1;
  sc.arena.reset();
  sc.ys.reset();
  if (m_threads > 1) {
    sc.arena = std::make_unique<tbb::task_arena>(m_threads);
    sc.ys = std::make_unique<tbb::enumerable_thread_specific<std::vector<double>>>(std::vector<double>(n, 0.0));
  }
  std::vector<std::vector<int>> kids(n);
  std::vector<int> roots, first(n), size(n, 1);
  std::vector<double> sw(fl);
  for (int k = 0; k < n0; ++k) first[k] = k;
  bool post = true;
  for (int k = 0; k < n0; ++k) {
    const int p = parent[k];
    if (p >= 0 && p < n0) {
      kids[p].push_back(k);
      sw[p] += sw[k];
      size[p] += size[k];
      first[p] = std::min(first[p], first[k]);
    } else {
      roots.push_back(k);
    }
  }
  for (int k = 0; k < n0; ++k) post = post && size[k] == k - first[k] + 1;
  if (post && m_threads > 1) {
    buildEtreeTasks(kids, sw, first, roots, sc.tasks);
  } else {
    Sched::Task all;
    all.lo = 0;
    all.hi = n0 - 1;
    sc.tasks.push_back(std::move(all));
  }
  sc.root = int(sc.tasks.size()) - 1;
}

bool SparseLdlt::factorRow(int k, const int* Ap, const int* Ai, const double* Ax, double* y) {
  const int* Li = m_Li.data();
  const int* Lp = m_Lp.data();
  double* Lx = m_Lx.data();
  const double* Dinv = m_Dinv.data();
  for (int p = Ap[k]; p < Ap[k + 1]; ++p)
    if (Ai[p] <= k) y[Ai[p]] += Ax[p];
  double d = y[k];
  y[k] = 0;
  for (int q = m_rowPtr[k]; q < m_rowPtr[k + 1]; ++q) {
    const int i = m_rowCol[q];
    const double yi = y[i];
    y[i] = 0;
    const double l = yi * Dinv[i];
    const int p2 = m_rowDest[q];
    for (int p = Lp[i]; p < p2; ++p) y[Li[p]] -= Lx[p] * yi;
    d -= l * yi;
    Lx[p2] = l;
  }
  m_D[k] = d;
  m_Dinv[k] = 1.0 / d;
  return d > 0;
}

// Trailing row k: its entries in the leading columns (L21 row k), with the updates restricted to
// leading rows; the Schur-complement row starts as A22's row.
void SparseLdlt::tailCouplings(int k, const int* Ap, const int* Ai, const double* Ax, double* y) {
  const int n0 = m_n0, T = m_T;
  const int* Li = m_Li.data();
  const int* Lp = m_Lp.data();
  double* Lx = m_Lx.data();
  double* Srow = &m_S[size_t(k - n0) * T];
  std::fill(Srow, Srow + (k - n0 + 1), 0.0);
  for (int p = Ap[k]; p < Ap[k + 1]; ++p) {
    const int r = Ai[p];
    if (r < n0) y[r] += Ax[p];
    else if (r <= k) Srow[r - n0] += Ax[p];
  }
  const int base = m_rowPtr[n0];
  for (int q = m_rowPtr[k]; q < m_rowPtr[k + 1]; ++q) {
    const int i = m_rowCol[q];
    if (i >= n0) continue;
    const double yi = y[i];
    y[i] = 0;
    const int pc = m_cut[i];
    for (int p = Lp[i]; p < pc; ++p) y[Li[p]] -= Lx[p] * yi;
    Lx[m_rowDest[q]] = yi * m_Dinv[i];
    m_W[q - base] = yi;
  }
}

// S(k, r) -= sum_i L21(k, i) D_i L21(r, i) for trailing r <= k.
void SparseLdlt::tailSchurRow(int k) {
  const int n0 = m_n0, T = m_T;
  const int* Li = m_Li.data();
  const double* Lx = m_Lx.data();
  double* Srow = &m_S[size_t(k - n0) * T] - n0;
  const int base = m_rowPtr[n0];
  for (int q = m_rowPtr[k]; q < m_rowPtr[k + 1]; ++q) {
    const int i = m_rowCol[q];
    if (i >= n0) continue;
    const double a = m_W[q - base];
    const int p2 = m_rowDest[q];
    for (int p = m_cut[i]; p <= p2; ++p) Srow[Li[p]] -= Lx[p] * a;
  }
}

// Dense up-looking LDL^T of the Schur complement (row-major lower triangle), written back into
// the trailing columns of L.
bool SparseLdlt::denseTail() {
  const int T = m_T, n0 = m_n0;
  double* S = m_S.data();
  double* W = m_W.data() + (m_W.size() - size_t(T));
  double* D = m_D.data() + n0;
  for (int k = 0; k < T; ++k) {
    double* Sk = S + size_t(k) * T;
    for (int r = 0; r < k; ++r) {
      const double s = Sk[r] - dot(W, S + size_t(r) * T, r);
      W[r] = s;
      Sk[r] = s / D[r];
    }
    const double d = Sk[k] - dot(W, Sk, k);
    D[k] = d;
    if (!(d > 0)) return false;
  }
  double* Lx = m_Lx.data();
  const int p0 = m_Lp[n0];
  for (size_t e = 0; e < m_tailDest.size(); ++e) Lx[p0 + int(e)] = S[m_tailDest[e]];
  return true;
}

bool SparseLdlt::factorize(const Eigen::SparseMatrix<double>& A) {
  const int* Ap = A.outerIndexPtr();
  const int* Ai = A.innerIndexPtr();
  const double* Ax = A.valuePtr();
  Sched& sc = *m_sched;
  sc.failed.store(false, std::memory_order_relaxed);
  const int n0 = m_n0, n = m_n;
  double* y = m_y.data();
  auto runRows = [&](const Sched::Task& t) {
    for (int k = t.lo; k <= t.hi; ++k) {
      if (sc.failed.load(std::memory_order_relaxed)) return;
      if (!factorRow(k, Ap, Ai, Ax, y)) sc.failed.store(true, std::memory_order_relaxed);
    }
    for (int k : t.path) {
      if (sc.failed.load(std::memory_order_relaxed)) return;
      if (!factorRow(k, Ap, Ai, Ax, y)) sc.failed.store(true, std::memory_order_relaxed);
    }
  };
  // Concurrent tasks work on disjoint subtrees, so they touch disjoint entries of y, L and D.
  std::function<void(int)> run = [&](int ti) {
    const Sched::Task& t = sc.tasks[ti];
    if (t.kids.size() > 1 && sc.arena) {
      tbb::task_group tg;
      for (size_t c = 1; c < t.kids.size(); ++c) tg.run([&run, &t, c] { run(t.kids[c]); });
      run(t.kids[0]);
      tg.wait();
    } else {
      for (int c : t.kids) run(c);
    }
    runRows(t);
  };
  auto body = [&] {
    run(sc.root);
    if (sc.failed.load() || m_T == 0) return;
    if (sc.arena) {
      tbb::parallel_for(tbb::blocked_range<int>(n0, n, 4), [&](const tbb::blocked_range<int>& r) {
        double* yt = sc.ys->local().data();
        for (int k = r.begin(); k < r.end(); ++k) tailCouplings(k, Ap, Ai, Ax, yt);
      });
      tbb::parallel_for(tbb::blocked_range<int>(n0, n, 4), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k < r.end(); ++k) tailSchurRow(k);
      });
    } else {
      for (int k = n0; k < n; ++k) tailCouplings(k, Ap, Ai, Ax, y);
      for (int k = n0; k < n; ++k) tailSchurRow(k);
    }
    if (!denseTail()) sc.failed.store(true);
  };
  if (sc.arena) sc.arena->execute(body);
  else body();
  if (sc.failed.load()) {
    // every finished row leaves y clean; a failed factorisation is discarded anyway
    std::fill(m_y.begin(), m_y.end(), 0.0);
    return false;
  }
  return true;
}

void SparseLdlt::solveInPlace(double* x) const {
  const int n = m_n;
  const int* Lp = m_Lp.data();
  const int* Li = m_Li.data();
  const double* Lx = m_Lx.data();
  for (int j = 0; j < n; ++j) {
    const double xj = x[j];
    for (int p = Lp[j]; p < Lp[j + 1]; ++p) x[Li[p]] -= Lx[p] * xj;
  }
  for (int j = 0; j < n; ++j) x[j] /= m_D[j];
  for (int j = n - 1; j >= 0; --j) {
    double s = x[j];
    for (int p = Lp[j]; p < Lp[j + 1]; ++p) s -= Lx[p] * x[Li[p]];
    x[j] = s;
  }
}

}  // namespace weft::sim
