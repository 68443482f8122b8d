// Small inputs the tests make themselves (no files needed): grid graphs on a plane or a torus,
// and OBJ text written to temporary files.
#pragma once
#include <cmath>
#include <fstream>
#include <string>

#include "weft/mesh_io.hpp"

namespace weft::test {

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
