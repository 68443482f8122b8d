// Lattice mesh extraction (see lattice_extraction.hpp; Instant Meshes §6). Own implementation.
#include "lattice_extraction.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

namespace weft::graph {
namespace {

std::uint64_t directedKey(int a, int b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}
std::uint64_t undirectedKey(int a, int b) { return a < b ? directedKey(a, b) : directedKey(b, a); }

struct DisjointSets {
  std::vector<int> parent;
  explicit DisjointSets(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
};

bool isUnitOffset(int N, const Vec2i& d) {
  const int ax = std::abs(d.x()), ay = std::abs(d.y());
  if (ax + ay == 1) return true;
  return N == 6 && d.x() == -d.y() && ax == 1;  // (1,-1), (-1,1): the third hexagonal direction
}

// The output graph during clean-up: sorted neighbour lists.
struct ClusterGraph {
  std::vector<Vec3> P, N;
  std::vector<double> S;  // local lattice edge length
  std::vector<bool> boundary, alive;
  std::vector<std::vector<int>> nb;

  bool hasEdge(int a, int b) const { return std::binary_search(nb[a].begin(), nb[a].end(), b); }
  void addEdge(int a, int b) {
    if (a == b || hasEdge(a, b)) return;
    nb[a].insert(std::lower_bound(nb[a].begin(), nb[a].end(), b), b);
    nb[b].insert(std::lower_bound(nb[b].begin(), nb[b].end(), a), a);
  }
  void removeEdge(int a, int b) {
    auto ea = std::lower_bound(nb[a].begin(), nb[a].end(), b);
    if (ea != nb[a].end() && *ea == b) nb[a].erase(ea);
    auto eb = std::lower_bound(nb[b].begin(), nb[b].end(), a);
    if (eb != nb[b].end() && *eb == a) nb[b].erase(eb);
  }
  // Merges `drop` into `keep` at their midpoint.
  void merge(int keep, int drop) {
    P[keep] = 0.5 * (P[keep] + P[drop]);
    S[keep] = 0.5 * (S[keep] + S[drop]);
    Vec3 n = N[keep] + N[drop];
    if (n.norm() > 1e-12) N[keep] = n.normalized();
    boundary[keep] = boundary[keep] || boundary[drop];
    std::vector<int> others = nb[drop];
    for (int x : others) {
      removeEdge(drop, x);
      if (x != keep) addEdge(keep, x);
    }
    alive[drop] = false;
  }
};

double triangleHeight(const Vec3& pi, const Vec3& pj, const Vec3& pk) {
  // Distance of pi from the line through pj, pk.
  Vec3 d = pk - pj;
  double len = d.norm();
  if (len <= 0) return (pi - pj).norm();
  return d.cross(pi - pj).norm() / len;
}

// Vertices lying (nearly) on an edge: i adjacent to j, j adjacent to k, i within 0.3 s of the line
// jk and jk the longest side: merge i into j or k when it is that close to one, otherwise replace
// the edge jk by the path j-i-k (i moves to the edge's midpoint).
int snapVertices(ClusterGraph& g) {
  int snapped = 0;
  for (int pass = 0; pass < 20; ++pass) {
    std::vector<std::tuple<double, int, int, int>> cand;
    const int n = static_cast<int>(g.P.size());
    for (int i = 0; i < n; ++i) {
      if (!g.alive[i]) continue;
      for (int j : g.nb[i])
        for (int k : g.nb[j]) {
          if (k == i) continue;
          double a = (g.P[j] - g.P[k]).norm(), b = (g.P[i] - g.P[j]).norm(), c = (g.P[i] - g.P[k]).norm();
          if (a <= std::max(b, c)) continue;
          double h = triangleHeight(g.P[i], g.P[j], g.P[k]);
          if (h < 0.3 * g.S[i]) cand.emplace_back(h / g.S[i], i, j, k);
        }
    }
    if (cand.empty()) break;
    std::sort(cand.begin(), cand.end());
    std::vector<bool> touched(n, false);
    int changed = 0;
    for (auto& [h, i, j, k] : cand) {
      if (touched[i] || touched[j] || touched[k]) continue;
      if (!g.alive[i] || !g.alive[j] || !g.alive[k] || !g.hasEdge(i, j) || !g.hasEdge(j, k)) continue;
      const double thresh = 0.3 * g.S[i];
      double b = (g.P[i] - g.P[j]).norm(), c = (g.P[i] - g.P[k]).norm();
      if (b < thresh || c < thresh) {
        g.merge(i, b < thresh ? j : k);
      } else {
        g.P[i] = 0.5 * (g.P[j] + g.P[k]);
        g.removeEdge(j, k);
        g.addEdge(i, k);
      }
      touched[i] = touched[j] = touched[k] = true;
      ++changed;
    }
    snapped += changed;
    if (changed == 0) break;
  }
  return snapped;
}

// Quads: an edge with exactly two triangles on it whose length matches a diagonal is removed.
int removeDiagonals(ClusterGraph& g) {
  int removed = 0;
  for (int pass = 0; pass < 10; ++pass) {
    std::vector<std::tuple<double, int, int>> cand;
    const int n = static_cast<int>(g.P.size());
    for (int i = 0; i < n; ++i) {
      if (!g.alive[i]) continue;
      for (int j : g.nb[i]) {
        if (j < i) continue;
        int tris = 0;
        double length = 0;
        for (int k : g.nb[i])
          if (k != j && g.hasEdge(j, k)) {
            ++tris;
            length += (g.P[k] - g.P[i]).norm() + (g.P[k] - g.P[j]).norm();
          }
        if (tris != 2) continue;
        double expected = length / 4.0 * std::sqrt(2.0), diag = (g.P[i] - g.P[j]).norm();
        cand.emplace_back(std::abs(diag - expected) / std::max(1e-300, std::min(diag, expected)), i, j);
      }
    }
    int changed = 0;
    std::sort(cand.begin(), cand.end());
    for (auto& [score, i, j] : cand) {
      int tris = 0;
      for (int k : g.nb[i])
        if (k != j && g.hasEdge(j, k)) ++tris;
      if (tris != 2) continue;
      g.removeEdge(i, j);
      ++changed;
    }
    removed += changed;
    if (changed == 0) break;
  }
  return removed;
}

int removeDangling(ClusterGraph& g) {
  int removed = 0;
  std::vector<int> stack;
  for (size_t i = 0; i < g.P.size(); ++i)
    if (g.alive[i] && g.nb[i].size() <= 1) stack.push_back(static_cast<int>(i));
  while (!stack.empty()) {
    int v = stack.back();
    stack.pop_back();
    if (!g.alive[v] || g.nb[v].size() > 1) continue;
    if (!g.nb[v].empty()) {
      int w = g.nb[v][0];
      g.removeEdge(v, w);
      if (g.nb[w].size() <= 1) stack.push_back(w);
    }
    g.alive[v] = false;
    ++removed;
  }
  return removed;
}

// Splits a closed walk into simple cycles (a vertex met again closes the loop since its first
// visit). Loops of fewer than three vertices (an edge walked there and back) are dropped.
std::vector<std::vector<int>> simpleCycles(const std::vector<int>& walk) {
  std::vector<std::vector<int>> out;
  std::vector<int> stack;
  std::unordered_map<int, size_t> at;
  for (int v : walk) {
    auto it = at.find(v);
    if (it != at.end()) {
      size_t p = it->second;
      std::vector<int> cycle(stack.begin() + static_cast<long>(p), stack.end());
      for (size_t k = p + 1; k < stack.size(); ++k) at.erase(stack[k]);
      stack.resize(p + 1);
      if (cycle.size() >= 3) out.push_back(std::move(cycle));
    } else {
      at[v] = stack.size();
      stack.push_back(v);
    }
  }
  if (stack.size() >= 3) out.push_back(std::move(stack));
  return out;
}

// Interior angle at b of the counter-clockwise polygon corner a -> b -> c (radians, 0 .. 2 pi).
double cornerAngle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& n) {
  Vec3 u = c - b, w = a - b;
  double ang = std::atan2(n.dot(u.cross(w)), u.dot(w));
  return ang < 0 ? ang + 2.0 * M_PI : ang;
}

}  // namespace

PolygonMesh extractLatticeMesh(const FieldGraph& fine, const std::vector<Vec3>& q,
                               const std::vector<Vec3>& o, const std::vector<bool>& onBoundary,
                               const LatticeExtractionOptions& opt, std::vector<Vec3>* normalsOut,
                               LatticeExtractionStats* statsOut) {
  LatticeExtractionStats stats;
  const int N = opt.N;
  const double s = opt.scale;
  const int nv = fine.size();

  // 1. Classify the fine edges by their lattice offset.
  std::vector<std::tuple<double, int, int>> collapse;
  std::vector<std::pair<int, int>> latticeEdges;
  for (int i = 0; i < nv; ++i)
    for (int k = fine.adjStart[i]; k < fine.adjStart[i + 1]; ++k) {
      int j = fine.adj[k];
      if (j <= i) continue;
      auto [qi, qj] = compatOrientation(N, q[i], fine.N[i], q[j], fine.N[j]);
      LatticePair lp = compatPosition(N, fine.V[i], fine.N[i], qi, o[i], fine.V[j], fine.N[j], qj, o[j],
                                      fine.scaleAt(i, s), fine.scaleAt(j, s));
      Vec2i d = lp.k0 - lp.k1;
      if (d.isZero()) collapse.emplace_back(lp.error, i, j);
      else if (isUnitOffset(N, d)) latticeEdges.emplace_back(i, j);
    }

  // 2. Collapse in order of increasing error, never across an existing lattice edge.
  DisjointSets ds(nv);
  std::vector<std::vector<int>> edgeEnds(nv);  // per root: fine vertices across lattice edges
  for (auto [i, j] : latticeEdges) edgeEnds[i].push_back(j), edgeEnds[j].push_back(i);
  std::vector<int> members(nv, 1);
  std::sort(collapse.begin(), collapse.end());
  for (auto& [err, i, j] : collapse) {
    int a = ds.find(i), b = ds.find(j);
    if (a == b) continue;
    if (edgeEnds[a].size() > edgeEnds[b].size()) std::swap(a, b);
    bool adjacent = false;
    for (int x : edgeEnds[a])
      if (ds.find(x) == b) {
        adjacent = true;
        break;
      }
    if (adjacent) {
      ++stats.collapseConflicts;
      continue;
    }
    ds.parent[a] = b;
    members[b] += members[a];
    edgeEnds[b].insert(edgeEnds[b].end(), edgeEnds[a].begin(), edgeEnds[a].end());
    std::vector<int>().swap(edgeEnds[a]);
    if (edgeEnds[b].size() > 64) {  // keep the lists short: one entry per neighbouring cluster
      for (int& x : edgeEnds[b]) x = ds.find(x);
      std::sort(edgeEnds[b].begin(), edgeEnds[b].end());
      edgeEnds[b].erase(std::unique(edgeEnds[b].begin(), edgeEnds[b].end()), edgeEnds[b].end());
    }
  }

  // 3. Clusters -> output vertices; spurious ones (a tenth of the mean size) dropped.
  std::vector<int> clusterOf(nv, -1), rootIndex(nv, -1);
  int nc = 0;
  double meanMembers = 0;
  int roots = 0;
  for (int i = 0; i < nv; ++i)
    if (ds.find(i) == i) meanMembers += members[i], ++roots;
  meanMembers /= std::max(1, roots);
  for (int i = 0; i < nv; ++i) {
    int r = ds.find(i);
    if (members[r] < 0.1 * meanMembers) {
      if (r == i) ++stats.spuriousClusters;
      continue;
    }
    if (rootIndex[r] < 0) rootIndex[r] = nc++;
    clusterOf[i] = rootIndex[r];
  }
  ClusterGraph g;
  g.P.assign(nc, Vec3::Zero());
  g.S.assign(nc, 0.0);
  g.N.assign(nc, Vec3::Zero());
  g.boundary.assign(nc, false);
  g.alive.assign(nc, true);
  g.nb.assign(nc, {});
  std::vector<double> wsum(nc, 0.0);
  for (int i = 0; i < nv; ++i) {
    int c = clusterOf[i];
    if (c < 0) continue;
    const double si = fine.scaleAt(i, s);
    double w = std::exp(-9.0 * (o[i] - fine.V[i]).squaredNorm() / (si * si));
    g.S[c] += w * si;
    g.P[c] += w * o[i];
    g.N[c] += w * fine.N[i];
    wsum[c] += w;
    if (onBoundary.size() == static_cast<size_t>(nv) && onBoundary[i]) g.boundary[c] = true;
  }
  for (int c = 0; c < nc; ++c) {
    g.P[c] /= std::max(wsum[c], 1e-300);
    g.S[c] = wsum[c] > 0 ? g.S[c] / wsum[c] : s;
    g.N[c] = g.N[c].norm() > 1e-12 ? Vec3(g.N[c].normalized()) : Vec3::UnitZ();
  }
  for (auto [i, j] : latticeEdges) {
    int a = clusterOf[i], b = clusterOf[j];
    if (a >= 0 && b >= 0 && a != b) g.addEdge(a, b);
  }
  for (int c = 0; c < nc; ++c)
    if (g.nb[c].empty()) g.alive[c] = false;
  stats.clusters = nc;

  // 4. Clean-up of the graph.
  stats.snapped = snapVertices(g);
  if (N == 4) stats.diagonalsRemoved = removeDiagonals(g);
  stats.danglingRemoved = removeDangling(g);

  // 5. Rotation system: neighbours counter-clockwise about the vertex normal.
  for (int v = 0; v < nc; ++v) {
    if (!g.alive[v]) continue;
    const Vec3& n = g.N[v];
    Vec3 e1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
    Vec3 e2 = n.cross(e1);
    auto angle = [&](int w) {
      Vec3 d = g.P[w] - g.P[v];
      return std::atan2(e2.dot(d), e1.dot(d));
    };
    std::sort(g.nb[v].begin(), g.nb[v].end(), [&](int a, int b) { return angle(a) < angle(b); });
  }
  std::vector<int> start(nc + 1, 0);
  for (int v = 0; v < nc; ++v) start[v + 1] = start[v] + (g.alive[v] ? static_cast<int>(g.nb[v].size()) : 0);
  auto slotOf = [&](int w, int v) {  // index of v in nb[w]
    const auto& l = g.nb[w];
    for (size_t k = 0; k < l.size(); ++k)
      if (l[k] == v) return static_cast<int>(k);
    return -1;
  };
  std::vector<bool> used(static_cast<size_t>(start[nc]), false);
  std::vector<std::vector<int>> walks;
  for (int v = 0; v < nc; ++v) {
    if (!g.alive[v]) continue;
    for (int k = 0; k < static_cast<int>(g.nb[v].size()); ++k) {
      if (used[start[v] + k]) continue;
      std::vector<int> walk;
      int cv = v, ck = k;
      while (!used[start[cv] + ck]) {
        used[start[cv] + ck] = true;
        walk.push_back(cv);
        int w = g.nb[cv][ck];
        int back = slotOf(w, cv);
        const int deg = static_cast<int>(g.nb[w].size());
        cv = w;
        ck = (back - 1 + deg) % deg;  // the face on the left of cv -> w turns here
      }
      walks.push_back(std::move(walk));
    }
  }

  // 6. Faces and holes.
  struct Face {
    std::vector<int> v;
    bool filled;
  };
  std::vector<Face> faces;
  std::unordered_set<std::uint64_t> edgeSet;
  for (int v = 0; v < nc; ++v)
    if (g.alive[v])
      for (int w : g.nb[v]) edgeSet.insert(undirectedKey(v, w));
  auto emitPolygon = [&](std::vector<int> c, bool filled) {
    auto P = [&](int i) { return g.P[c[(i + c.size()) % c.size()]]; };
    auto Nn = [&](int i) { return g.N[c[(i + c.size()) % c.size()]]; };
    if (N == 6) {
      while (c.size() > 3) {
        const int k = static_cast<int>(c.size());
        double best = 1e300;
        int bi = -1;
        for (int i = 0; i < k; ++i) {
          int a = c[i], b = c[(i + 2) % k];
          double score = std::abs(cornerAngle(P(i), P(i + 1), P(i + 2), Nn(i + 1)) - M_PI / 3.0);
          if (edgeSet.count(undirectedKey(a, b))) score += 10.0;  // would duplicate an edge
          if (score < best) best = score, bi = i;
        }
        faces.push_back({{c[bi], c[(bi + 1) % k], c[(bi + 2) % k]}, true});
        edgeSet.insert(undirectedKey(c[bi], c[(bi + 2) % k]));
        c.erase(c.begin() + (bi + 1) % k);
      }
    } else {
      while (c.size() > 5) {
        const int k = static_cast<int>(c.size());
        double best = 1e300;
        int bi = -1;
        for (int i = 0; i < k; ++i) {
          double score = std::abs(cornerAngle(P(i), P(i + 1), P(i + 2), Nn(i + 1)) - M_PI / 2.0) +
                         std::abs(cornerAngle(P(i + 1), P(i + 2), P(i + 3), Nn(i + 2)) - M_PI / 2.0);
          if (edgeSet.count(undirectedKey(c[i], c[(i + 3) % k]))) score += 10.0;
          if (score < best) best = score, bi = i;
        }
        faces.push_back({{c[bi], c[(bi + 1) % k], c[(bi + 2) % k], c[(bi + 3) % k]}, true});
        edgeSet.insert(undirectedKey(c[bi], c[(bi + 3) % k]));
        int r1 = (bi + 1) % k, r2 = (bi + 2) % k;
        c.erase(c.begin() + std::max(r1, r2));
        c.erase(c.begin() + std::min(r1, r2));
      }
    }
    faces.push_back({std::move(c), filled});
  };
  for (const auto& walk : walks) {
    for (auto& cycle : simpleCycles(walk)) {
      const int k = static_cast<int>(cycle.size());
      if (k <= opt.maxFaceSize) {
        emitPolygon(std::move(cycle), k != (N == 6 ? 3 : 4));
        continue;
      }
      int nb = 0;
      for (int v : cycle) nb += g.boundary[v] ? 1 : 0;
      if (!opt.closedTarget && nb >= 0.3 * k) {
        ++stats.boundaryLoops;
        continue;
      }
      ++stats.holesFilled;
      emitPolygon(std::move(cycle), true);
    }
  }

  // 7. Manifold: every directed edge in one face at most (regular faces win over filled ones).
  std::stable_sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) { return !a.filled && b.filled; });
  std::vector<std::vector<int>> kept;
  {
    std::unordered_set<std::uint64_t> directed;
    for (auto& f : faces) {
      bool ok = true;
      for (size_t i = 0; i < f.v.size() && ok; ++i)
        if (directed.count(directedKey(f.v[i], f.v[(i + 1) % f.v.size()]))) ok = false;
      if (!ok) {
        ++stats.droppedFaces;
        continue;
      }
      for (size_t i = 0; i < f.v.size(); ++i) directed.insert(directedKey(f.v[i], f.v[(i + 1) % f.v.size()]));
      kept.push_back(std::move(f.v));
    }
  }

  // 8. Interior vertices of valence 2 (two faces sharing two consecutive edges) are removed.
  for (int pass = 0; pass < 10; ++pass) {
    std::unordered_map<std::uint64_t, int> edgeFaces;
    for (const auto& f : kept)
      for (size_t i = 0; i < f.size(); ++i) ++edgeFaces[undirectedKey(f[i], f[(i + 1) % f.size()])];
    std::vector<int> valence(nc, 0);
    std::vector<bool> bnd(nc, false);
    for (auto& [key, count] : edgeFaces) {
      int a = static_cast<int>(key >> 32), b = static_cast<int>(key & 0xffffffffu);
      ++valence[a], ++valence[b];
      if (count == 1) bnd[a] = bnd[b] = true;
    }
    bool changed = false;
    for (auto& f : kept) {
      auto it = std::remove_if(f.begin(), f.end(), [&](int v) { return valence[v] == 2 && !bnd[v]; });
      if (it != f.end()) f.erase(it, f.end()), changed = true;
    }
    for (int v = 0; v < nc; ++v)
      if (valence[v] == 2 && !bnd[v]) ++stats.valenceTwoRemoved;
    kept.erase(std::remove_if(kept.begin(), kept.end(), [](const std::vector<int>& f) { return f.size() < 3; }),
               kept.end());
    if (!changed) break;
  }

  // 9. The largest edge-connected component, vertices renumbered.
  std::vector<std::vector<int>> result;
  {
    DisjointSets fs(static_cast<int>(kept.size()));
    std::unordered_map<std::uint64_t, int> firstFace;
    for (size_t f = 0; f < kept.size(); ++f)
      for (size_t i = 0; i < kept[f].size(); ++i) {
        auto [it, inserted] = firstFace.emplace(undirectedKey(kept[f][i], kept[f][(i + 1) % kept[f].size()]),
                                                static_cast<int>(f));
        if (!inserted) fs.parent[fs.find(static_cast<int>(f))] = fs.find(it->second);
      }
    std::unordered_map<int, int> size;
    int bestRoot = -1, bestSize = 0;
    for (size_t f = 0; f < kept.size(); ++f) {
      int r = fs.find(static_cast<int>(f));
      if (++size[r] > bestSize) bestSize = size[r], bestRoot = r;
    }
    for (size_t f = 0; f < kept.size(); ++f)
      if (fs.find(static_cast<int>(f)) == bestRoot) result.push_back(kept[f]);
      else ++stats.droppedFaces;
  }
  std::vector<int> remap(nc, -1);
  int nOut = 0;
  for (auto& f : result)
    for (int& v : f) {
      if (remap[v] < 0) remap[v] = nOut++;
      v = remap[v];
    }
  PolygonMesh mesh;
  mesh.V.resize(nOut, 3);
  std::vector<Vec3> normals(nOut);
  for (int v = 0; v < nc; ++v)
    if (remap[v] >= 0) mesh.V.row(remap[v]) = g.P[v].transpose(), normals[remap[v]] = g.N[v];
  mesh.faces = std::move(result);
  if (normalsOut) *normalsOut = std::move(normals);
  if (statsOut) *statsOut = stats;
  return mesh;
}

}  // namespace weft::graph
