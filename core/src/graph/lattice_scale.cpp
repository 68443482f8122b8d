// Conformal lattice scale (see lattice_scale.hpp). One sparse Cholesky solve (sim::SymmetricSolver).
#include "lattice_scale.hpp"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "weft/sim/equilibrium.hpp"

namespace weft::graph {

std::vector<double> conformalLatticeScale(const TriangleMesh& mesh, const std::vector<FieldSingularity>& cones,
                                          int N, const LatticeScaleOptions& opt) {
  const int nv = static_cast<int>(mesh.V.rows());
  std::vector<double> angleSum(nv, 0.0), area(nv, 0.0), rhs(nv, 0.0);
  std::unordered_map<std::uint64_t, double> w;  // cotangent weight per edge (i < j)
  std::unordered_map<std::uint64_t, int> edgeFaces;
  auto key = [](int a, int b) {
    if (a > b) std::swap(a, b);
    return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
  };
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    int v[3] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    Eigen::Vector3d p[3] = {mesh.V.row(v[0]), mesh.V.row(v[1]), mesh.V.row(v[2])};
    const double a = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e1 = p[(k + 1) % 3] - p[k], e2 = p[(k + 2) % 3] - p[k];
      const double cross = e1.cross(e2).norm(), dot = e1.dot(e2);
      angleSum[v[k]] += std::atan2(cross, dot);
      area[v[k]] += a / 3.0;
      // The angle at k weighs the opposite edge.
      w[key(v[(k + 1) % 3], v[(k + 2) % 3])] += 0.5 * dot / std::max(cross, 1e-12);
      ++edgeFaces[key(v[k], v[(k + 1) % 3])];
    }
  }
  std::vector<bool> boundary(nv, false);
  for (auto& [k, c] : edgeFaces)
    if (c == 1) boundary[k >> 32] = boundary[k & 0xffffffffu] = true;
  for (const auto& c : cones) {
    if (c.face < 0 || c.face >= mesh.F.rows()) continue;
    for (int k = 0; k < 3; ++k) rhs[mesh.F(c.face, k)] += 2.0 * M_PI * c.index / N / 3.0;
  }
  double interiorSum = 0;
  int nb = 0;
  for (int i = 0; i < nv; ++i) {
    if (boundary[i]) {
      ++nb;
      rhs[i] = 0;
      continue;
    }
    rhs[i] -= 2.0 * M_PI - angleSum[i];
    interiorSum += rhs[i];
  }
  double meanArea = 0;
  for (double a : area) meanArea += a;
  meanArea /= std::max(1, nv);
  // Closed: the sum is ~0 by Gauss-Bonnet (indices sum to N chi); remove what rounding leaves.
  for (int i = 0; i < nv; ++i) {
    if (nb > 0) {
      if (boundary[i]) rhs[i] = -interiorSum / nb;
    } else {
      rhs[i] -= interiorSum * area[i] / (meanArea * nv);
    }
  }
  std::vector<Eigen::Triplet<double>> t;
  std::vector<double> diag(nv, 0.0);
  double meanW = 0;
  for (auto& [k, wk] : w) {
    const int i = static_cast<int>(k >> 32), j = static_cast<int>(k & 0xffffffffu);
    const double c = std::max(wk, 1e-6);  // clamped > 0: an M-matrix, positive semi-definite
    t.emplace_back(i, j, -c);
    diag[i] += c, diag[j] += c;
    meanW += c;
  }
  meanW /= std::max<size_t>(1, w.size());
  for (int i = 0; i < nv; ++i) t.emplace_back(i, i, diag[i] + 1e-8 * meanW * area[i] / meanArea);
  Eigen::SparseMatrix<double> L(nv, nv);
  L.setFromTriplets(t.begin(), t.end());
  sim::SymmetricSolver solver(sim::LinearSolverKind::Cholmod, sim::SparseOrdering::Amd);
  std::vector<double> scale(nv, 1.0);
  if (!solver.factorize(L)) return scale;
  const Eigen::VectorXd u = solver.solve(Eigen::Map<const Eigen::VectorXd>(rhs.data(), nv));
  double total = 0, meanU = 0;
  for (int i = 0; i < nv; ++i) meanU += area[i] * u[i], total += area[i];
  meanU /= total;
  const double lim = std::log(std::max(1.0, opt.maxRatio));
  double density = 0;
  for (int i = 0; i < nv; ++i) {
    const double e = std::clamp(-opt.strength * (u[i] - meanU), -lim, lim);
    scale[i] = std::exp(e);
    density += area[i] / (scale[i] * scale[i]);
  }
  const double norm = std::sqrt(density / total);  // area mean of 1/r^2 -> 1
  for (double& r : scale) r *= norm;
  return scale;
}

}  // namespace weft::graph
