// Supernodal left-looking sparse Cholesky with a dense trailing supernode; see supernodal_llt.hpp.
#include "supernodal_llt.hpp"

#include "sparse_common.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <tuple>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace weft::sim {

namespace {
// updates or panels with at least this many columns use Eigen's blocked kernels
constexpr int kBlasColumns = 12;


using MapM = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
using CMapM = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

// The update of panel P (m rows, first column f) by the columns [p1, p1 + ncol) of the descendant
// panel LK (mk rows, nck columns, rows rk): for each target column c, the column
// sum_t L_K(p1 + c:, t) L_K(p1 + c, t) scattered through rel (positions in P). NC > 0: nck known at
// compile time (the sum over t then stays in registers); NC = 0: any nck, through tmp.
template <int NC>
void updateCols(const double* LK, int mk, int nck, int p1, int ncol, const int* rk, const int* rel, double* P,
                int m, int f, double* tmp) {
  for (int c = 0; c < ncol; ++c) {
    const int j = p1 + c;
    const int len = mk - j;
    double* dst = P + size_t(rk[j] - f) * m;
    const int* rl = rel + c;
    if constexpr (NC > 0) {
      double a[NC];
      const double* col[NC];
      for (int t = 0; t < NC; ++t) {
        col[t] = LK + size_t(t) * mk + j;
        a[t] = col[t][0];
      }
      int i = 0;
#if defined(__SSE2__)
      // two rows at a time in SSE2 registers (the baseline x86-64 ISA); each entry's sum is formed
      // in the same order as in the scalar loop, so the factor is the same bit for bit (unless a
      // build for an FMA target contracts one loop and not the other); ~7% fewer instructions
      // per torus factorisation
      __m128d av[NC];
      for (int t = 0; t < NC; ++t) av[t] = _mm_set1_pd(a[t]);
      for (; i + 2 <= len; i += 2) {
        __m128d s = _mm_mul_pd(_mm_loadu_pd(col[0] + i), av[0]);
        for (int t = 1; t < NC; ++t) s = _mm_add_pd(s, _mm_mul_pd(_mm_loadu_pd(col[t] + i), av[t]));
        dst[rl[i]] -= _mm_cvtsd_f64(s);
        dst[rl[i + 1]] -= _mm_cvtsd_f64(_mm_unpackhi_pd(s, s));
      }
#endif
      for (; i < len; ++i) {
        double s = col[0][i] * a[0];
        for (int t = 1; t < NC; ++t) s += col[t][i] * a[t];
        dst[rl[i]] -= s;
      }
    } else {
      {
        const double* col = LK + j;
        const double a = col[0];
        for (int i = 0; i < len; ++i) tmp[i] = col[i] * a;
      }
      for (int t = 1; t < nck; ++t) {
        const double* col = LK + size_t(t) * mk + j;
        const double a = col[0];
        for (int i = 0; i < len; ++i) tmp[i] += col[i] * a;
      }
      for (int i = 0; i < len; ++i) dst[rl[i]] -= tmp[i];
    }
  }
}
}  // namespace

// per-thread workspace
struct SupernodalLlt::Work {
  std::vector<int> map, rel;
  std::vector<double> tmp, C;
  void init(int n, int maxRows) {
    map.assign(size_t(n), 0);
    rel.assign(size_t(maxRows), 0);
    tmp.assign(size_t(maxRows), 0.0);
    C.clear();
  }
};

// Task tree over the supernodes (as in SparseLdlt): a task runs its kids (in parallel), then its
// own range [lo, hi] of supernodes (a whole small subtree, contiguous in the postorder), then its
// path of supernodes (increasing).
struct SupernodalLlt::Sched {
  using Task = EtreeTask;
  std::vector<Task> tasks;
  int root = -1;
  int maxRows = 0;
  std::unique_ptr<tbb::task_arena> arena;
  std::unique_ptr<tbb::enumerable_thread_specific<Work>> works;
  std::atomic<bool> failed{false};
};

SupernodalLlt::SupernodalLlt() : m_sched(std::make_unique<Sched>()), m_work(std::make_unique<Work>()) {}
SupernodalLlt::~SupernodalLlt() = default;

void SupernodalLlt::analyze(const Eigen::SparseMatrix<double>& A, int threads, int minTail,
                            const std::vector<int>* valueIndex) {
  const int n = int(A.rows());
  m_n = n;
  m_threads = std::max(1, threads);
  const int* Ap = A.outerIndexPtr();
  const int* Ai = A.innerIndexPtr();
  const std::vector<int> parent = etree(Ap, Ai, n);
  // column counts (below the diagonal) and column patterns of L, rows increasing
  std::vector<int> cnt(n, 0), tags(n, -1);
  for (int k = 0; k < n; ++k) {
    tags[k] = k;
    for (int p = Ap[k]; p < Ap[k + 1]; ++p)
      for (int i = Ai[p]; i < k && tags[i] != k; i = parent[i]) {
        ++cnt[i];
        tags[i] = k;
      }
  }
  std::vector<int> Lp(n + 1, 0);
  for (int k = 0; k < n; ++k) Lp[k + 1] = Lp[k] + cnt[k];
  std::vector<int> Li(static_cast<size_t>(Lp[n])), fill(n, 0);
  std::fill(tags.begin(), tags.end(), -1);
  for (int k = 0; k < n; ++k) {
    tags[k] = k;
    for (int p = Ap[k]; p < Ap[k + 1]; ++p)
      for (int i = Ai[p]; i < k && tags[i] != k; i = parent[i]) {
        Li[size_t(Lp[i] + fill[i]++)] = k;
        tags[i] = k;
      }
  }
  double total = 0;
  for (int j = 0; j < n; ++j) total += 0.5 * double(cnt[j]) * (cnt[j] + 1);

  // the dense trailing supernode: SparseLdlt's rule (the largest T whose block of L is at least
  // 90% full and whose dense factorisation costs at most a quarter of the total work)
  m_T = 0;
  if (minTail > 0 && n >= minTail) {
    double inside = 0;
    for (int T = 1; T <= std::min(n, 2048); ++T) {
      inside += cnt[n - T];
      const double dens = T > 1 ? inside / (0.5 * double(T) * (T - 1)) : 1.0;
      if (T >= minTail && dens >= 0.9 && double(T) * T * T / 6 <= 0.25 * total) m_T = T;
    }
  }
  const int n0 = n - m_T;

  // fundamental supernodes of the leading columns, then the tail
  m_super.assign(1, 0);
  for (int j = 1; j < n0; ++j)
    if (!(parent[j - 1] == j && cnt[j - 1] == cnt[j] + 1)) m_super.push_back(j);
  if (n0 > 0) m_super.push_back(n0);
  if (m_T > 0) m_super.push_back(n);
  const int ns = int(m_super.size()) - 1;
  std::vector<int> supOf(n);
  for (int s = 0; s < ns; ++s)
    for (int j = m_super[s]; j < m_super[s + 1]; ++j) supOf[j] = s;

  // row structure: own columns, then the pattern of the last column below it
  m_rowPtr.assign(ns + 1, 0);
  m_rows.clear();
  m_off.assign(ns + 1, 0);
  m_nnz = 0;
  m_flops = 0;
  int maxRows = 0;
  for (int s = 0; s < ns; ++s) {
    const int f = m_super[s], l = m_super[s + 1];
    for (int j = f; j < l; ++j) m_rows.push_back(j);
    if (l <= n0)
      for (int p = Lp[l - 1]; p < Lp[l]; ++p) m_rows.push_back(Li[size_t(p)]);
    m_rowPtr[s + 1] = int(m_rows.size());
    const int m = m_rowPtr[s + 1] - m_rowPtr[s], nc = l - f;
    maxRows = std::max(maxRows, m);
    m_off[s + 1] = m_off[s] + size_t(m) * size_t(nc);
    for (int c = 0; c < nc; ++c) {
      m_nnz += size_t(m - c);
      m_flops += 0.5 * double(m - c) * (m - c + 1);
    }
  }
  m_sparent.assign(ns, -1);
  for (int s = 0; s < ns; ++s) {
    const int nc = m_super[s + 1] - m_super[s];
    if (m_rowPtr[s + 1] - m_rowPtr[s] > nc) m_sparent[s] = supOf[m_rows[size_t(m_rowPtr[s] + nc)]];
  }

  // updates: supernode K reaches each supernode J its rows below its columns fall into
  std::vector<int> ucount(ns + 1, 0);
  auto forUpdates = [&](auto&& f) {
    for (int k = 0; k < ns; ++k) {
      const int r0 = m_rowPtr[k], m = m_rowPtr[k + 1] - r0, nc = m_super[k + 1] - m_super[k];
      for (int p = nc; p < m;) {
        const int J = supOf[m_rows[size_t(r0 + p)]];
        const int p1 = p;
        while (p < m && m_rows[size_t(r0 + p)] < m_super[J + 1]) ++p;
        f(J, Update{k, p1, p});
      }
    }
  };
  forUpdates([&](int J, const Update&) { ++ucount[J + 1]; });
  m_updPtr.assign(ns + 1, 0);
  for (int s = 0; s < ns; ++s) m_updPtr[s + 1] = m_updPtr[s] + ucount[s + 1];
  m_upd.assign(size_t(m_updPtr[ns]), Update{0, 0, 0});
  {
    std::vector<int> pos(m_updPtr.begin(), m_updPtr.end() - 1);
    forUpdates([&](int J, const Update& u) { m_upd[size_t(pos[J]++)] = u; });
  }

  // where each entry of A goes: upper entry (i, k), i <= k, is row k of column i
  std::vector<int> lcount(n + 1, 0);
  for (int k = 0; k < n; ++k)
    for (int p = Ap[k]; p < Ap[k + 1]; ++p)
      if (Ai[p] <= k) ++lcount[Ai[p] + 1];
  for (int i = 0; i < n; ++i) lcount[i + 1] += lcount[i];
  std::vector<int> lent(static_cast<size_t>(lcount[n])), lrow(static_cast<size_t>(lcount[n])), lpos(lcount.begin(), lcount.end() - 1);
  for (int k = 0; k < n; ++k)
    for (int p = Ap[k]; p < Ap[k + 1]; ++p)
      if (Ai[p] <= k) {
        lrow[size_t(lpos[Ai[p]])] = k;
        lent[size_t(lpos[Ai[p]]++)] = p;
      }
  m_aPtr.assign(ns + 1, 0);
  m_aSrc.clear();
  m_aDst.clear();
  std::vector<int> map(n, -1);
  for (int s = 0; s < ns; ++s) {
    const int r0 = m_rowPtr[s], m = m_rowPtr[s + 1] - r0, f = m_super[s];
    for (int q = 0; q < m; ++q) map[m_rows[size_t(r0 + q)]] = q;
    for (int i = f; i < m_super[s + 1]; ++i) {
      for (int e = lcount[i]; e < lcount[i + 1]; ++e) {
        const int p = lent[size_t(e)];
        m_aSrc.push_back(valueIndex ? (*valueIndex)[size_t(p)] : p);
        m_aDst.push_back(map[lrow[size_t(e)]] + (i - f) * m);
      }
    }
    m_aPtr[s + 1] = int(m_aSrc.size());
    {
      // read the values in memory order
      std::vector<std::pair<int, int>> e(size_t(m_aPtr[s + 1] - m_aPtr[s]));
      for (size_t q = 0; q < e.size(); ++q) e[q] = {m_aSrc[m_aPtr[s] + q], m_aDst[m_aPtr[s] + q]};
      std::sort(e.begin(), e.end());
      for (size_t q = 0; q < e.size(); ++q) std::tie(m_aSrc[m_aPtr[s] + q], m_aDst[m_aPtr[s] + q]) = e[q];
    }
  }
  m_Lx.assign(m_off[ns], 0.0);
  m_work->init(n, maxRows);

  // task tree over the supernodes
  Sched& sc = *m_sched;
  sc.tasks.clear();
  sc.root = -1;
  sc.maxRows = maxRows;
  sc.arena.reset();
  sc.works.reset();
  std::vector<double> sw(ns, 0.0);  // work of each supernode, then of its subtree
  for (int s = 0; s < ns; ++s) {
    const int m = m_rowPtr[s + 1] - m_rowPtr[s], nc = m_super[s + 1] - m_super[s];
    for (int c = 0; c < nc; ++c) sw[s] += 0.5 * double(m - c) * (m - c + 1);
    for (int u = m_updPtr[s]; u < m_updPtr[s + 1]; ++u) {
      const Update& up = m_upd[size_t(u)];
      const int mk = m_rowPtr[up.k + 1] - m_rowPtr[up.k], nck = m_super[up.k + 1] - m_super[up.k];
      sw[s] += double(nck) * (up.p2 - up.p1) * (mk - up.p1);
    }
  }
  if (m_threads > 1) {
    sc.arena = std::make_unique<tbb::task_arena>(m_threads);
    sc.works = std::make_unique<tbb::enumerable_thread_specific<Work>>([n, maxRows] {
      Work w;
      w.init(n, maxRows);
      return w;
    });
    std::vector<std::vector<int>> kids(ns);
    std::vector<int> roots, first(ns);
    for (int s = 0; s < ns; ++s) first[s] = s;
    for (int s = 0; s < ns; ++s) {
      const int p = m_sparent[s];
      if (p >= 0) {
        kids[p].push_back(s);
        sw[p] += sw[s];
        first[p] = std::min(first[p], first[s]);
      } else {
        roots.push_back(s);
      }
    }
    buildEtreeTasks(kids, sw, first, roots, sc.tasks);
  } else {
    Sched::Task t;
    t.lo = 0;
    t.hi = ns - 1;
    sc.tasks.push_back(std::move(t));
  }
  sc.root = int(sc.tasks.size()) - 1;
}

bool SupernodalLlt::factorSuper(int s, const double* Ax, Work& w) {
  const int f = m_super[s], nc = m_super[s + 1] - f;
  const int r0 = m_rowPtr[s], m = m_rowPtr[s + 1] - r0;
  const int* rows = m_rows.data() + r0;
  double* P = m_Lx.data() + m_off[s];
  std::fill(P, P + size_t(m) * nc, 0.0);
  for (int e = m_aPtr[s]; e < m_aPtr[s + 1]; ++e) P[m_aDst[size_t(e)]] = Ax[m_aSrc[size_t(e)]];
  int* map = w.map.data();
  for (int q = 0; q < m; ++q) map[rows[q]] = q;
  int* rel = w.rel.data();
  double* tmp = w.tmp.data();
  for (int u = m_updPtr[s]; u < m_updPtr[s + 1]; ++u) {
    const Update up = m_upd[size_t(u)];
    const int k = up.k, p1 = up.p1, p2 = up.p2;
    const int mk = m_rowPtr[k + 1] - m_rowPtr[k], nck = m_super[k + 1] - m_super[k];
    const int* rk = m_rows.data() + m_rowPtr[k];
    const double* LK = m_Lx.data() + m_off[k];
    const int nr = mk - p1, ncol = p2 - p1;
    for (int i = 0; i < nr; ++i) rel[i] = map[rk[p1 + i]];
    if (nck >= kBlasColumns && ncol >= 4) {
      // C = L_K(p1:, :) L_K(p1:p2, :)^T by Eigen's GEMM, then the lower part scattered
      if (w.C.size() < size_t(nr) * ncol) w.C.resize(size_t(nr) * ncol);
      Eigen::Map<Eigen::MatrixXd> C(w.C.data(), nr, ncol);
      const CMapM L(LK + p1, nr, nck, Eigen::OuterStride<>(mk));
      C.noalias() = L * L.topRows(ncol).transpose();
      for (int c = 0; c < ncol; ++c) {
        double* dst = P + size_t(rk[p1 + c] - f) * m;
        const double* src = w.C.data() + size_t(c) * nr;
        for (int i = c; i < nr; ++i) dst[rel[i]] -= src[i];
      }
      continue;
    }
    switch (nck) {
      case 1: updateCols<1>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 2: updateCols<2>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 3: updateCols<3>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 4: updateCols<4>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 5: updateCols<5>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 6: updateCols<6>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 7: updateCols<7>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 8: updateCols<8>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 9: updateCols<9>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 10: updateCols<10>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 11: updateCols<11>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      case 12: updateCols<12>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
      default: updateCols<0>(LK, mk, nck, p1, ncol, rk, rel, P, m, f, tmp); break;
    }
  }
  // dense factorisation of the panel
  if (nc >= kBlasColumns) {
    MapM Pm(P, m, nc, Eigen::OuterStride<>(m));
    Eigen::Ref<Eigen::MatrixXd> diag = Pm.topRows(nc);
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(diag);  // in place
    if (llt.info() != Eigen::Success) return false;
    for (int c = 0; c < nc; ++c)
      if (!(P[size_t(c) * m + c] > 0)) return false;
    if (m > nc) {
      auto B = Pm.bottomRows(m - nc);
      Pm.topRows(nc).triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(B);
    }
    return true;
  }
  for (int c = 0; c < nc; ++c) {
    double* col = P + size_t(c) * m;
    for (int c2 = 0; c2 < c; ++c2) {
      const double* src = P + size_t(c2) * m;
      const double a = src[c];
      for (int i = c; i < m; ++i) col[i] -= a * src[i];
    }
    const double d = col[c];
    if (!(d > 0)) return false;
    const double sd = std::sqrt(d), r = 1.0 / sd;
    col[c] = sd;
    for (int i = c + 1; i < m; ++i) col[i] *= r;
  }
  return true;
}

bool SupernodalLlt::factorize(const double* Ax) {
  Sched& sc = *m_sched;
  sc.failed.store(false, std::memory_order_relaxed);
  auto runOwn = [&](const Sched::Task& t, Work& w) {
    for (int s = t.lo; s <= t.hi; ++s) {
      if (sc.failed.load(std::memory_order_relaxed)) return;
      if (!factorSuper(s, Ax, w)) sc.failed.store(true, std::memory_order_relaxed);
    }
    for (int s : t.path) {
      if (sc.failed.load(std::memory_order_relaxed)) return;
      if (!factorSuper(s, Ax, w)) sc.failed.store(true, std::memory_order_relaxed);
    }
  };
  if (!sc.arena) {
    runOwn(sc.tasks[size_t(sc.root)], *m_work);
    return !sc.failed.load();
  }
  // Concurrent tasks work on disjoint subtrees: each panel reads only its descendants' panels.
  std::function<void(int)> run = [&](int ti) {
    const Sched::Task& t = sc.tasks[size_t(ti)];
    if (t.kids.size() > 1) {
      tbb::task_group tg;
      for (size_t c = 1; c < t.kids.size(); ++c) tg.run([&run, &t, c] { run(t.kids[c]); });
      run(t.kids[0]);
      tg.wait();
    } else {
      for (int c : t.kids) run(c);
    }
    runOwn(t, sc.works->local());
  };
  sc.arena->execute([&] { run(sc.root); });
  return !sc.failed.load();
}

int SupernodalLlt::maxColumns() const {
  int w = 0;
  for (size_t s = 0; s + 1 < m_super.size(); ++s) w = std::max(w, m_super[s + 1] - m_super[s]);
  return w;
}

namespace {
// The forward and backward steps of one supernode with nc = NC columns known at compile time: the
// rows below the diagonal block are updated in one pass over them (the NC contributions summed in
// registers, in the column order of the generic loop, from 0), and the NC dot products of the
// backward step share one pass over t (each with dot()'s four partial sums): the same operations
// per entry as the generic code, so the same result bit for bit.
template <int NC>
void forwardSuper(const double* P, int m, double* xs, const int* below, int nb, double* x) {
  double xc[NC];
  for (int c = 0; c < NC; ++c) {
    const double* col = P + size_t(c) * m;
    xc[c] = xs[c] / col[c];
    xs[c] = xc[c];
    for (int i = c + 1; i < NC; ++i) xs[i] -= col[i] * xc[c];
  }
  const double* cb[NC];
  for (int c = 0; c < NC; ++c) cb[c] = P + size_t(c) * m + NC;
  for (int i = 0; i < nb; ++i) {
    double v = 0.0;
    for (int c = 0; c < NC; ++c) v += cb[c][i] * xc[c];
    x[below[i]] -= v;
  }
}
template <int NC>
void backwardSuper(const double* P, int m, double* xs, const double* t, int nb) {
  double s[NC][4];
  const double* cb[NC];
  for (int c = 0; c < NC; ++c) {
    cb[c] = P + size_t(c) * m + NC;
    s[c][0] = s[c][1] = s[c][2] = s[c][3] = 0;
  }
  int j = 0;
  for (; j + 4 <= nb; j += 4)
    for (int c = 0; c < NC; ++c) {
      s[c][0] += cb[c][j] * t[j];
      s[c][1] += cb[c][j + 1] * t[j + 1];
      s[c][2] += cb[c][j + 2] * t[j + 2];
      s[c][3] += cb[c][j + 3] * t[j + 3];
    }
  for (; j < nb; ++j)
    for (int c = 0; c < NC; ++c) s[c][0] += cb[c][j] * t[j];
  for (int c = NC - 1; c >= 0; --c) {
    const double* col = P + size_t(c) * m;
    double v = xs[c];
    for (int i = c + 1; i < NC; ++i) v -= col[i] * xs[i];
    xs[c] = (v - ((s[c][0] + s[c][1]) + (s[c][2] + s[c][3]))) / col[c];
  }
}
}  // namespace

void SupernodalLlt::solveInPlace(double* x) const {
  const int ns = int(m_super.size()) - 1;
  // per supernode: the diagonal block by columns, the rows below as one dense block (accumulated
  // in tmp, scattered / gathered once); supernodes of <= 8 columns (almost all) in the kernels above
  std::vector<double> tmp(size_t(m_sched->maxRows), 0.0);
  double* t = tmp.data();
  for (int s = 0; s < ns; ++s) {
    const int f = m_super[s], nc = m_super[s + 1] - f;
    const int r0 = m_rowPtr[s], m = m_rowPtr[s + 1] - r0, nb = m - nc;
    const int* below = m_rows.data() + r0 + nc;
    const double* P = m_Lx.data() + m_off[s];
    double* xs = x + f;
    switch (nc) {
      case 1: forwardSuper<1>(P, m, xs, below, nb, x); continue;
      case 2: forwardSuper<2>(P, m, xs, below, nb, x); continue;
      case 3: forwardSuper<3>(P, m, xs, below, nb, x); continue;
      case 4: forwardSuper<4>(P, m, xs, below, nb, x); continue;
      case 5: forwardSuper<5>(P, m, xs, below, nb, x); continue;
      case 6: forwardSuper<6>(P, m, xs, below, nb, x); continue;
      case 7: forwardSuper<7>(P, m, xs, below, nb, x); continue;
      case 8: forwardSuper<8>(P, m, xs, below, nb, x); continue;
      default: break;
    }
    std::fill(t, t + nb, 0.0);
    for (int c = 0; c < nc; ++c) {
      const double* col = P + size_t(c) * m;
      const double xc = xs[c] / col[c];
      xs[c] = xc;
      for (int i = c + 1; i < nc; ++i) xs[i] -= col[i] * xc;
      const double* cb = col + nc;
      for (int i = 0; i < nb; ++i) t[i] += cb[i] * xc;
    }
    for (int i = 0; i < nb; ++i) x[below[i]] -= t[i];
  }
  for (int s = ns - 1; s >= 0; --s) {
    const int f = m_super[s], nc = m_super[s + 1] - f;
    const int r0 = m_rowPtr[s], m = m_rowPtr[s + 1] - r0, nb = m - nc;
    const int* below = m_rows.data() + r0 + nc;
    const double* P = m_Lx.data() + m_off[s];
    double* xs = x + f;
    for (int i = 0; i < nb; ++i) t[i] = x[below[i]];
    switch (nc) {
      case 1: backwardSuper<1>(P, m, xs, t, nb); continue;
      case 2: backwardSuper<2>(P, m, xs, t, nb); continue;
      case 3: backwardSuper<3>(P, m, xs, t, nb); continue;
      case 4: backwardSuper<4>(P, m, xs, t, nb); continue;
      case 5: backwardSuper<5>(P, m, xs, t, nb); continue;
      case 6: backwardSuper<6>(P, m, xs, t, nb); continue;
      case 7: backwardSuper<7>(P, m, xs, t, nb); continue;
      case 8: backwardSuper<8>(P, m, xs, t, nb); continue;
      default: break;
    }
    for (int c = nc - 1; c >= 0; --c) {
      const double* col = P + size_t(c) * m;
      double v = xs[c];
      for (int i = c + 1; i < nc; ++i) v -= col[i] * xs[i];
      xs[c] = (v - dot(col + nc, t, nb)) / col[c];
    }
  }
}

}  // namespace weft::sim
