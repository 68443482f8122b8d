// Built-in target surfaces (see weft/builtin_targets.hpp).
#include "weft/builtin_targets.hpp"

#include <cmath>
#include <map>

#include "weft/errors.hpp"

namespace weft {

TriangleMesh makeIcosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> V = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& v : V) v.normalize();
  std::vector<Eigen::Vector3i> F = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V.push_back((V[a] + V[b]).normalized());
      return mid[key] = (int)V.size() - 1;
    };
    std::vector<Eigen::Vector3i> G;
    for (auto& f : F) {
      int a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      G.push_back({f[0], a, c});
      G.push_back({f[1], b, a});
      G.push_back({f[2], c, b});
      G.push_back({a, b, c});
    }
    F.swap(G);
  }
  TriangleMesh m;
  m.V.resize((Eigen::Index)V.size(), 3);
  m.F.resize((Eigen::Index)F.size(), 3);
  for (size_t i = 0; i < V.size(); ++i) m.V.row((Eigen::Index)i) = V[i].transpose();
  for (size_t i = 0; i < F.size(); ++i) m.F.row((Eigen::Index)i) = F[i].transpose();
  return m;
}

TriangleMesh makeEllipsoid(double a, double b, double c, int subdivisions) {
  TriangleMesh m = makeIcosphere(subdivisions);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    m.V(i, 0) *= a;
    m.V(i, 1) *= b;
    m.V(i, 2) *= c;
  }
  return m;
}

std::vector<std::string> builtinTargetNames() { return {"ellipsoid", "sphere"}; }

TriangleMesh makeBuiltinTarget(const std::string& name) {
  if (name == "ellipsoid") return makeEllipsoid(1.0, 0.8, 0.65, 4);
  if (name == "sphere") return makeIcosphere(4);
  std::string all;
  for (auto& n : builtinTargetNames()) all += (all.empty() ? "" : ", ") + n;
  throw InputError("unknown built-in target '" + name + "' (available: " + all + ")");
}

}  // namespace weft
