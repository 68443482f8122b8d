// Position field on a multiresolution hierarchy (see position_field.hpp; Instant Meshes §4-5).
// Written from the paper's description; the hierarchy is a plain greedy vertex-pair collapse.
#include "position_field.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

namespace weft::graph {
namespace {

constexpr double kSin60 = 0.86602540378443864676;

Vec3 projectTangent(const Vec3& v, const Vec3& n) { return v - n.dot(v) * n; }

Vec3 anyTangent(const Vec3& n) {
  Vec3 a = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return n.cross(a).normalized();
}

// Floor of the lattice coordinates of p in (o, q, t, s).
Vec2i latticeFloorIndex(int N, const Vec3& o, const Vec3& q, const Vec3& t, const Vec3& p, double s) {
  Vec3 d = p - o;
  double dq = q.dot(d), dt = t.dot(d);
  double a, b;
  if (N == 6) {  // dual basis of (q, t) with q . t = 1/2
    a = (4.0 * dq - 2.0 * dt) / (3.0 * s);
    b = (-2.0 * dq + 4.0 * dt) / (3.0 * s);
  } else {
    a = dq / s;
    b = dt / s;
  }
  return {static_cast<int>(std::floor(a)), static_cast<int>(std::floor(b))};
}

}  // namespace

Vec3 rotateTangent(const Vec3& q, const Vec3& n, double angle) {
  return std::cos(angle) * q + std::sin(angle) * n.cross(q);
}

Vec3 secondAxis(int N, const Vec3& q, const Vec3& n) {
  return N == 6 ? Vec3(0.5 * q + kSin60 * n.cross(q)) : Vec3(n.cross(q));
}

std::pair<Vec3, Vec3> compatOrientation(int N, const Vec3& q0, const Vec3& n0, const Vec3& q1,
                                        const Vec3& n1) {
  // Representatives up to sign: N/2 directions each (0, 60, 120 deg or 0, 90 deg).
  const int half = N / 2;
  Vec3 A[3], B[3];
  A[0] = q0, B[0] = q1;
  if (N == 6) {
    const Vec3 c0 = n0.cross(q0), c1 = n1.cross(q1);
    A[1] = 0.5 * q0 + kSin60 * c0, A[2] = -0.5 * q0 + kSin60 * c0;
    B[1] = 0.5 * q1 + kSin60 * c1, B[2] = -0.5 * q1 + kSin60 * c1;
  } else {
    A[1] = n0.cross(q0), B[1] = n1.cross(q1);
  }
  double best = -1;
  int bi = 0, bj = 0;
  for (int i = 0; i < half; ++i)
    for (int j = 0; j < half; ++j) {
      double d = std::abs(A[i].dot(B[j]));
      if (d > best) best = d, bi = i, bj = j;
    }
  double sign = A[bi].dot(B[bj]) < 0 ? -1.0 : 1.0;
  return {A[bi], sign * B[bj]};
}

Vec3 alignDirection(int N, const Vec3& q0, const Vec3& n0, const Vec3& q1, const Vec3& n1) {
  (void)n0;
  const Vec3 c1 = n1.cross(q1);
  Vec3 cand[3];
  int half;
  if (N == 6) {
    cand[0] = q1, cand[1] = 0.5 * q1 + kSin60 * c1, cand[2] = -0.5 * q1 + kSin60 * c1, half = 3;
  } else {
    cand[0] = q1, cand[1] = c1, half = 2;
  }
  Vec3 best = q1;
  double bestAbs = -1;
  for (int k = 0; k < half; ++k) {
    double d = cand[k].dot(q0);
    if (std::abs(d) > bestAbs) bestAbs = std::abs(d), best = d < 0 ? Vec3(-cand[k]) : cand[k];
  }
  return best;
}

Vec3 latticePoint(int N, const Vec3& o, const Vec3& q, const Vec3& n, const Vec2i& k, double s) {
  return o + s * (k.x() * q + k.y() * secondAxis(N, q, n));
}

Vec2i latticeRoundIndex(int N, const Vec3& o, const Vec3& q, const Vec3& n, const Vec3& p, double s) {
  const Vec3 t = secondAxis(N, q, n);
  Vec2i k = latticeFloorIndex(N, o, q, t, p, s);
  Vec2i best = k;
  double bestD = std::numeric_limits<double>::infinity();
  for (int c = 0; c < 4; ++c) {
    Vec2i kc = k + Vec2i(c & 1, c >> 1);
    double d = (o + s * (kc.x() * q + kc.y() * t) - p).squaredNorm();
    if (d < bestD) bestD = d, best = kc;
  }
  return best;
}

Vec3 middlePoint(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1) {
  // min |x-p0|^2 + |x-p1|^2 subject to n0.(x-p0) = 0, n1.(x-p1) = 0 (Lagrange multipliers).
  const Vec3 m = 0.5 * (p0 + p1);
  const double c = n0.dot(n1);
  const double a = 4.0 * n0.dot(m - p0), b = 4.0 * n1.dot(m - p1);
  const double inv = 1.0 / (1.0 - c * c + 1e-4);
  const double l0 = (a - c * b) * inv, l1 = (b - c * a) * inv;
  return m - 0.25 * (l0 * n0 + l1 * n1);
}

LatticePair compatPosition(int N, const Vec3& p0, const Vec3& n0, const Vec3& q0, const Vec3& o0,
                           const Vec3& p1, const Vec3& n1, const Vec3& q1, const Vec3& o1, double s0,
                           double s1) {
  const Vec3 t0 = secondAxis(N, q0, n0), t1 = secondAxis(N, q1, n1);
  const Vec3 m = middlePoint(p0, n0, p1, n1);
  const Vec2i f0 = latticeFloorIndex(N, o0, q0, t0, m, s0), f1 = latticeFloorIndex(N, o1, q1, t1, m, s1);
  LatticePair best;
  best.error = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    Vec2i k0 = f0 + Vec2i(i & 1, i >> 1);
    Vec3 x0 = o0 + s0 * (k0.x() * q0 + k0.y() * t0);
    for (int j = 0; j < 4; ++j) {
      Vec2i k1 = f1 + Vec2i(j & 1, j >> 1);
      Vec3 x1 = o1 + s1 * (k1.x() * q1 + k1.y() * t1);
      double e = (x0 - x1).squaredNorm();
      if (e < best.error) best = {k0, k1, x0, x1, e};
    }
  }
  return best;
}

FieldGraph buildFieldGraph(const TriangleMesh& mesh) {
  FieldGraph g;
  const int nv = static_cast<int>(mesh.V.rows());
  g.V.resize(nv);
  g.N.assign(nv, Vec3::Zero());
  g.area.assign(nv, 0.0);
  for (int v = 0; v < nv; ++v) g.V[v] = mesh.V.row(v);
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(static_cast<size_t>(mesh.F.rows()) * 6);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    Vec3 n = (g.V[b] - g.V[a]).cross(g.V[c] - g.V[a]);
    double area = 0.5 * n.norm();
    for (int k = 0; k < 3; ++k) {
      int v = mesh.F(f, k);
      g.N[v] += n;  // area weighted
      g.area[v] += area / 3.0;
    }
    for (auto [x, y] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
      pairs.emplace_back(x, y);
      pairs.emplace_back(y, x);
    }
  }
  for (int v = 0; v < nv; ++v) {
    double len = g.N[v].norm();
    g.N[v] = len > 0 ? Vec3(g.N[v] / len) : Vec3::UnitZ();
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  g.adjStart.assign(nv + 1, 0);
  for (auto& p : pairs) ++g.adjStart[p.first + 1];
  for (int v = 0; v < nv; ++v) g.adjStart[v + 1] += g.adjStart[v];
  g.adj.resize(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) g.adj[k] = pairs[k].second;  // sorted by first
  g.weight.assign(pairs.size(), 1.0);
  return g;
}

FieldHierarchy buildHierarchy(FieldGraph fine, int coarsestSize) {
  FieldHierarchy h;
  h.levels.push_back(std::move(fine));
  while (h.levels.back().size() > coarsestSize) {
    const FieldGraph& g = h.levels.back();
    const int n = g.size();
    // Collapse candidates: similar normals and small merged area first (balanced growth).
    std::vector<std::tuple<double, int, int>> cand;
    cand.reserve(g.adj.size() / 2);
    for (int i = 0; i < n; ++i)
      for (int k = g.adjStart[i]; k < g.adjStart[i + 1]; ++k) {
        int j = g.adj[k];
        if (j <= i) continue;
        double score = g.N[i].dot(g.N[j]) / (g.area[i] + g.area[j] + 1e-300);
        cand.emplace_back(-score, i, j);
      }
    std::sort(cand.begin(), cand.end());
    std::vector<int> parent(n, -1);
    int np = 0;
    for (auto& [score, i, j] : cand) {
      if (parent[i] >= 0 || parent[j] >= 0) continue;
      parent[i] = parent[j] = np++;
    }
    for (int i = 0; i < n; ++i)
      if (parent[i] < 0) parent[i] = np++;
    if (np >= n) break;  // no edges left to collapse
    FieldGraph c;
    c.V.assign(np, Vec3::Zero());
    c.N.assign(np, Vec3::Zero());
    c.area.assign(np, 0.0);
    if (!g.relScale.empty()) c.relScale.assign(np, 0.0);
    for (int i = 0; i < n; ++i) {
      int p = parent[i];
      double a = g.area[i] + 1e-300;
      c.V[p] += a * g.V[i];
      c.N[p] += a * g.N[i];
      c.area[p] += a;
      if (!g.relScale.empty()) c.relScale[p] += a * g.relScale[i];
    }
    for (int p = 0; p < np; ++p) {
      c.V[p] /= c.area[p];
      if (!c.relScale.empty()) c.relScale[p] /= c.area[p];
      double len = c.N[p].norm();
      c.N[p] = len > 0 ? Vec3(c.N[p] / len) : Vec3::UnitZ();
    }
    std::vector<std::tuple<int, int, double>> edges;
    edges.reserve(g.adj.size());
    for (int i = 0; i < n; ++i)
      for (int k = g.adjStart[i]; k < g.adjStart[i + 1]; ++k) {
        int a = parent[i], b = parent[g.adj[k]];
        if (a != b) edges.emplace_back(a, b, g.weight[k]);
      }
    std::sort(edges.begin(), edges.end());
    c.adjStart.assign(np + 1, 0);
    for (size_t k = 0; k < edges.size();) {
      size_t e = k;
      double w = 0;
      while (e < edges.size() && std::get<0>(edges[e]) == std::get<0>(edges[k]) &&
             std::get<1>(edges[e]) == std::get<1>(edges[k]))
        w += std::get<2>(edges[e++]);
      c.adj.push_back(std::get<1>(edges[k]));
      c.weight.push_back(w);
      ++c.adjStart[std::get<0>(edges[k]) + 1];
      k = e;
    }
    for (int p = 0; p < np; ++p) c.adjStart[p + 1] += c.adjStart[p];
    h.parent.push_back(std::move(parent));
    h.levels.push_back(std::move(c));
  }
  return h;
}

int levelForEdgeLength(const FieldHierarchy& h, double edge) {
  int best = 0;
  for (int l = 0; l < static_cast<int>(h.levels.size()); ++l) {
    const FieldGraph& g = h.levels[l];
    double sum = 0;
    for (int i = 0; i < g.size(); ++i)
      for (int k = g.adjStart[i]; k < g.adjStart[i + 1]; ++k) sum += (g.V[i] - g.V[g.adj[k]]).norm();
    double mean = sum / std::max<size_t>(1, g.adj.size());
    if (mean <= edge) best = l;
    else break;
  }
  return best;
}

std::vector<std::vector<Vec3>> restrictDirections(const FieldHierarchy& h, const std::vector<Vec3>& q,
                                                  int N, int from) {
  const int L = static_cast<int>(h.levels.size());
  std::vector<std::vector<Vec3>> Q(L);
  const FieldGraph& g0 = h.levels[from];
  Q[from].resize(g0.size());
  for (int i = 0; i < g0.size(); ++i) {
    Vec3 v = projectTangent(q[i], g0.N[i]);
    Q[from][i] = v.norm() > 1e-12 ? Vec3(v.normalized()) : anyTangent(g0.N[i]);
  }
  for (int l = from; l + 1 < L; ++l) {
    const FieldGraph& g = h.levels[l];
    const FieldGraph& c = h.levels[l + 1];
    std::vector<Vec3> sum(c.size(), Vec3::Zero());
    std::vector<int> first(c.size(), -1);
    for (int i = 0; i < g.size(); ++i) {
      int p = h.parent[l][i];
      if (first[p] < 0) {
        first[p] = i;
        sum[p] = g.area[i] * Q[l][i];
      } else {
        int f = first[p];
        sum[p] += g.area[i] * alignDirection(N, Q[l][f], g.N[f], Q[l][i], g.N[i]);
      }
    }
    Q[l + 1].resize(c.size());
    for (int p = 0; p < c.size(); ++p) {
      Vec3 v = projectTangent(sum[p], c.N[p]);
      Q[l + 1][p] = v.norm() > 1e-12 ? Vec3(v.normalized()) : anyTangent(c.N[p]);
    }
  }
  return Q;
}

std::vector<Vec3> solvePositionField(const FieldHierarchy& h, const std::vector<std::vector<Vec3>>& Q,
                                     const PositionFieldOptions& opt, int finest) {
  const int N = opt.N, L = static_cast<int>(h.levels.size());
  const double s = opt.scale;
  std::vector<Vec3> o = h.levels.back().V;
  for (int l = L - 1; l >= finest; --l) {
    const FieldGraph& g = h.levels[l];
    const std::vector<Vec3>& q = Q[l];
    if (l < L - 1) {
      std::vector<Vec3> oc(g.size());
      for (int i = 0; i < g.size(); ++i) {
        Vec3 x = o[h.parent[l][i]];
        x -= g.N[i].dot(x - g.V[i]) * g.N[i];
        const double si = g.scaleAt(i, s);
        oc[i] = latticePoint(N, x, q[i], g.N[i], latticeRoundIndex(N, x, q[i], g.N[i], g.V[i], si), si);
      }
      o = std::move(oc);
    }
    const int sweeps = opt.sweepsPerLevel + (l == finest ? opt.fineSweeps : 0);
    for (int sweep = 0; sweep < sweeps; ++sweep) {
      for (int i = 0; i < g.size(); ++i) {
        const Vec3& n = g.N[i];
        const Vec3& p = g.V[i];
        const double si = g.scaleAt(i, s);
        Vec3 sum = o[i];
        double wsum = 0;
        for (int k = g.adjStart[i]; k < g.adjStart[i + 1]; ++k) {
          int j = g.adj[k];
          double w = g.weight[k];
          LatticePair lp = compatPosition(N, p, n, q[i], sum, g.V[j], g.N[j], q[j], o[j], si, g.scaleAt(j, s));
          sum = (lp.x0 * wsum + lp.x1 * w) / (wsum + w);
          wsum += w;
          sum -= n.dot(sum - p) * n;
        }
        o[i] = latticePoint(N, sum, q[i], n, latticeRoundIndex(N, sum, q[i], n, p, si), si);
      }
    }
  }
  return o;
}

}  // namespace weft::graph
