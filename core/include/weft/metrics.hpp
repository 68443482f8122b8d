// Fit metrics against the target surface (reference-notes.md §10): sim_fit = max distance of the
// ribbon surface corners to the target / bounding-box diagonal; mean_fit = mean distance / diagonal.
#pragma once
#include <Eigen/Core>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft {

struct FitMetrics {
  double maxDistance = 0, meanDistance = 0;  // model units
  double maxRelative = 0, meanRelative = 0;  // divided by the diagonal
};

// Exact point-to-triangle-mesh distances (AABB tree), in parallel.
std::vector<double> distancesToSurface(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& points);

FitMetrics computeFit(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& points, double diagonal);

}  // namespace weft
