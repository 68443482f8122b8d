// Closest-point and squared-distance queries on a weft::TriangleMesh (CGAL AABB tree, exact
// point-triangle projection). Used by the simulation's target attraction (reference-notes §4) and
// by the sim_fit metric. The tree is built once in the constructor; queries are const and may run
// concurrently. Units: those of the mesh.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft {

struct ClosestPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  int face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // of `point` in `face`
  double squaredDistance = 0;
  // Where on the triangle the projection lands: 2 = interior (direction = unit face normal),
  // 1 = on an edge (direction = unit edge direction), 0 = at a vertex (direction = 0).
  int featureDim = 2;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
};

class SurfaceQuery {
 public:
  // Throws InputError if the mesh has no faces.
  explicit SurfaceQuery(const TriangleMesh& mesh);
  ~SurfaceQuery();
  SurfaceQuery(const SurfaceQuery&) = delete;
  SurfaceQuery& operator=(const SurfaceQuery&) = delete;

  ClosestPoint closest(const Eigen::Vector3d& p) const;
  // Many points, in parallel over `threads` (0 = default TBB concurrency).
  std::vector<ClosestPoint> closest(const std::vector<Eigen::Vector3d>& points, int threads = 0) const;
  double squaredDistance(const Eigen::Vector3d& p) const;
  // Max over points of the distance to the surface (parallel).
  double maxDistance(const std::vector<Eigen::Vector3d>& points, int threads = 0) const;
  const TriangleMesh& mesh() const;
  double boundingBoxDiagonal() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace weft
