// TargetDistance: BVH over the target triangles, closest-point distance queries.
#include "weft/render/target_distance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace weft::render {

double pointTriangleDistanceSquared(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Voronoi-region walk of the closest point (Ericson 2005, ClosestPtPointTriangle).
  Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  Eigen::Vector3d bp = p - b;
  double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    double v = d1 / (d1 - d3);
    return (p - (a + v * ab)).squaredNorm();
  }
  Eigen::Vector3d cp = p - c;
  double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    double w = d2 / (d2 - d6);
    return (p - (a + w * ac)).squaredNorm();
  }
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (p - (b + w * (c - b))).squaredNorm();
  }
  double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) {  // degenerate triangle: nearest of its edges
    return std::min({(p - a).squaredNorm(), (p - b).squaredNorm(), (p - c).squaredNorm()});
  }
  double v = vb / denom, w = vc / denom;
  return (p - (a + ab * v + ac * w)).squaredNorm();
}

TargetDistance::TargetDistance(const TriangleMesh& mesh) {
  m_tris.reserve(mesh.F.rows());
  for (int f = 0; f < mesh.F.rows(); ++f)
    m_tris.push_back({mesh.V.row(mesh.F(f, 0)).transpose(), mesh.V.row(mesh.F(f, 1)).transpose(),
                      mesh.V.row(mesh.F(f, 2)).transpose()});
  m_order.resize(m_tris.size());
  std::iota(m_order.begin(), m_order.end(), 0);
  if (!m_tris.empty()) {
    m_nodes.reserve(2 * m_tris.size() / 2 + 8);
    build(0, static_cast<int>(m_tris.size()));
  }
}

int TargetDistance::build(int begin, int end) {
  int index = static_cast<int>(m_nodes.size());
  m_nodes.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int i = begin; i < end; ++i)
    for (const auto& v : m_tris[m_order[i]]) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  m_nodes[index].lo = lo;
  m_nodes[index].hi = hi;
  m_nodes[index].begin = begin;
  m_nodes[index].end = end;
  if (end - begin <= 4) return index;
  int axis;
  (hi - lo).maxCoeff(&axis);
  int mid = (begin + end) / 2;
  auto centroid = [&](int t) { return m_tris[t][0][axis] + m_tris[t][1][axis] + m_tris[t][2][axis]; };
  std::nth_element(m_order.begin() + begin, m_order.begin() + mid, m_order.begin() + end,
                   [&](int a, int b) { return centroid(a) < centroid(b); });
  int l = build(begin, mid);
  int r = build(mid, end);
  m_nodes[index].left = l;
  m_nodes[index].right = r;
  return index;
}

double TargetDistance::distance(const Eigen::Vector3d& p) const {
  if (m_nodes.empty()) return std::numeric_limits<double>::infinity();
  auto boxDist2 = [&](const Node& n) {
    Eigen::Vector3d d = (n.lo - p).cwiseMax(Eigen::Vector3d::Zero()).cwiseMax(p - n.hi);
    return d.squaredNorm();
  };
  double best = std::numeric_limits<double>::infinity();
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = m_nodes[stack[--top]];
    if (boxDist2(n) >= best) continue;
    if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const auto& t = m_tris[m_order[i]];
        best = std::min(best, pointTriangleDistanceSquared(p, t[0], t[1], t[2]));
      }
      continue;
    }
    double dl = boxDist2(m_nodes[n.left]), dr = boxDist2(m_nodes[n.right]);
    // Push the farther child first so the nearer one is explored first.
    if (dl < dr) {
      if (dr < best) stack[top++] = n.right;
      if (dl < best) stack[top++] = n.left;
    } else {
      if (dl < best) stack[top++] = n.left;
      if (dr < best) stack[top++] = n.right;
    }
  }
  return std::sqrt(best);
}

}  // namespace weft::render
