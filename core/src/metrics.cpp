// Fit metrics (see weft/metrics.hpp).
#include "weft/metrics.hpp"

#include <cmath>

#include "weft/surface_query.hpp"

namespace weft {

std::vector<double> distancesToSurface(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& points) {
  std::vector<double> out(points.size(), 0.0);
  if (points.empty()) return out;
  SurfaceQuery q(mesh);
  auto cp = q.closest(points);
  for (size_t i = 0; i < points.size(); ++i) out[i] = std::sqrt(cp[i].squaredDistance);
  return out;
}

FitMetrics computeFit(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& points, double diagonal) {
  FitMetrics m;
  auto d = distancesToSurface(mesh, points);
  double sum = 0;
  for (double x : d) { m.maxDistance = std::max(m.maxDistance, x); sum += x; }
  m.meanDistance = d.empty() ? 0 : sum / (double)d.size();
  double diag = diagonal > 0 ? diagonal : 1;
  m.maxRelative = m.maxDistance / diag;
  m.meanRelative = m.meanDistance / diag;
  return m;
}

}  // namespace weft
