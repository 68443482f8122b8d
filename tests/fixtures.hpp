// Small inputs the tests make themselves (no files needed): grid graphs on a plane or a torus,
// and OBJ text written to temporary files.
#pragma once
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include "weft/mesh_io.hpp"

namespace weft::test {

// Reference distance from p to triangle abc (Ericson, Real-Time Collision Detection 5.1.5: the
// Voronoi-region walk), for brute-force checks of the library's accelerated queries.
inline double pointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

// Brute-force distance from p to a triangle mesh (min over all faces).
inline double bruteForceDistance(const Eigen::Vector3d& p, const TriangleMesh& m) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    best = std::min(best, pointTriangleDistance(p, m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2))));
  return best;
}

// (m+1) x (m+1) planar grid: interior valence 4, edges valence 3, corners valence 2.
inline WeaveGraph planarGridGraph(int m, double spacing = 1.0) {
  WeaveGraph g;
  auto id = [&](int i, int j) { return i * (m + 1) + j; };
  for (int i = 0; i <= m; ++i)
    for (int j = 0; j <= m; ++j) g.nodes.emplace_back(i * spacing, j * spacing, 0.05 * std::sin(i + 2.0 * j));
  for (int i = 0; i <= m; ++i)
    for (int j = 0; j <= m; ++j) {
      if (i < m) g.edges.push_back({id(i, j), id(i + 1, j)});
      if (j < m) g.edges.push_back({id(i, j), id(i, j + 1)});
    }
  return g;
}

// m x m grid on a torus (major R, minor r): all valence 4, 2m closed ribbons.
inline WeaveGraph torusGridGraph(int m, double R = 2.0, double r = 0.8) {
  WeaveGraph g;
  auto id = [&](int i, int j) { return ((i + m) % m) * m + ((j + m) % m); };
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      double u = 2 * M_PI * i / m, v = 2 * M_PI * j / m;
      g.nodes.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      g.edges.push_back({id(i, j), id(i + 1, j)});
      g.edges.push_back({id(i, j), id(i, j + 1)});
    }
  return g;
}

// Planar spider web: K concentric rings (closed ribbons) crossed by M radial spokes (open ribbons
// from the innermost to the outermost ring; their ends are valence-3 crossings).
inline WeaveGraph webGraph(int K, int M) {
  WeaveGraph g;
  auto id = [&](int k, int j) { return k * M + ((j + M) % M); };
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < M; ++j) {
      double a = 2 * M_PI * j / M, r = 1.0 + k;
      g.nodes.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
    }
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < M; ++j) {
      g.edges.push_back({id(k, j), id(k, j + 1)});
      if (k + 1 < K) g.edges.push_back({id(k, j), id(k + 1, j)});
    }
  return g;
}

inline std::string writeText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

}  // namespace weft::test
