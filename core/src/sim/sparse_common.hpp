// Pieces shared by the two sparse factorisations (internal to weft_core; sparse_ldlt.cpp,
// supernodal_llt.cpp): the elimination tree, a four-way dot product, and the task tree.
// Task tree over an elimination forest: nodes are rows (LDL^T) or supernodes (LL^T),
// postordered so that every subtree is a contiguous range [first[v], v]. A task first runs its kids
// (in parallel), then its own range [lo, hi] (a whole small subtree, serially), then its path (a
// chain of the tree, increasing). Subtrees holding less than 1/64 of the total work become serial
// tasks; a path follows the tree down while exactly one child is big. The tree depends only on the
// structure, so the factor does not depend on the thread count.
#pragma once
#include <algorithm>
#include <functional>
#include <vector>

namespace weft::sim {

// Elimination tree of an upper-triangle CSC pattern (Liu's algorithm as in Davis' LDL).
inline std::vector<int> etree(const int* Ap, const int* Ai, int n) {
  std::vector<int> parent(n, -1), tags(n, -1);
  for (int k = 0; k < n; ++k) {
    tags[k] = k;
    for (int p = Ap[k]; p < Ap[k + 1]; ++p)
      for (int i = Ai[p]; i < k && tags[i] != k; i = parent[i]) {
        if (parent[i] == -1) parent[i] = k;
        tags[i] = k;
      }
  }
  return parent;
}

// sum a[i] b[i] in four interleaved partial sums (vectorisable without reassociation flags; the
// summation order is fixed, so results do not depend on the caller)
inline double dot(const double* a, const double* b, int n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    s0 += a[j] * b[j];
    s1 += a[j + 1] * b[j + 1];
    s2 += a[j + 2] * b[j + 2];
    s3 += a[j + 3] * b[j + 3];
  }
  for (; j < n; ++j) s0 += a[j] * b[j];
  return (s0 + s1) + (s2 + s3);
}

struct EtreeTask {
  int lo = 0, hi = -1;
  std::vector<int> path, kids;
};

// kids[v]: children of v; sw[v]: work of v's whole subtree; first[v]: the first node of v's subtree;
// roots: the forest's roots. Appends the tasks to `tasks`, the top one last.
inline void buildEtreeTasks(const std::vector<std::vector<int>>& kids, const std::vector<double>& sw,
                            const std::vector<int>& first, const std::vector<int>& roots,
                            std::vector<EtreeTask>& tasks) {
  double all = 0;
  for (int r : roots) all += sw[r];
  const double cutoff = all / 64;
  auto serialTask = [&](int v) {
    EtreeTask t;
    t.lo = first[v];
    t.hi = v;
    tasks.push_back(std::move(t));
    return int(tasks.size()) - 1;
  };
  std::function<int(int)> build = [&](int s) -> int {
    EtreeTask t;
    for (int v = s;;) {
      t.path.push_back(v);
      std::vector<int> big;
      for (int c : kids[v]) {
        if (sw[c] >= cutoff) big.push_back(c);
        else t.kids.push_back(serialTask(c));
      }
      if (big.size() == 1) {
        v = big[0];
        continue;
      }
      for (int c : big) t.kids.push_back(build(c));
      break;
    }
    std::reverse(t.path.begin(), t.path.end());
    tasks.push_back(std::move(t));
    return int(tasks.size()) - 1;
  };
  EtreeTask top;
  for (int r : roots) top.kids.push_back(sw[r] >= cutoff ? build(r) : serialTask(r));
  tasks.push_back(std::move(top));
}

}  // namespace weft::sim
