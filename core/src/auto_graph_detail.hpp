// Internal interface between auto_graph.cpp (graph construction, plain Eigen) and
// auto_graph_cgal.cpp (the only translation unit of the auto-graph code that includes CGAL:
// isotropic remeshing and closest-point queries). Model units.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <string>

#include "weft/mesh_io.hpp"

namespace weft::auto_graph_detail {

// Repairs the triangle soup (duplicate points, degenerate faces), orients it into a manifold
// Surface_mesh and remeshes it isotropically to edge length `edgeLength` with `iterations`
// iterations; boundary edges are split/collapsed and relaxed along the boundary. Vertices are
// projected onto the input surface. Throws InputError(sourceName, 0, ...) when the input is not a
// usable surface.
// `oriented` (optional) receives the repaired, consistently oriented input triangles: build the
// SurfaceProjector on it so that closestPointFacing's normal test agrees with the remesh.
TriangleMesh remeshIsotropic(const TriangleMesh& target, double edgeLength, int iterations,
                             const std::string& sourceName, TriangleMesh* oriented = nullptr);

// Repairs and orients the target as remeshIsotropic does, then splits every edge longer than
// maxEdge (CGAL split_long_edges; vertices stay on the input surface, which is unchanged).
TriangleMesh refineLongEdges(const TriangleMesh& target, double maxEdge, const std::string& sourceName,
                             TriangleMesh* oriented = nullptr);

// Closest points on a triangle mesh (CGAL AABB tree over its non-degenerate triangles).
class SurfaceProjector {
 public:
  explicit SurfaceProjector(const TriangleMesh& target);
  ~SurfaceProjector();
  SurfaceProjector(const SurfaceProjector&) = delete;
  SurfaceProjector& operator=(const SurfaceProjector&) = delete;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& p) const;
  // Closest point among the triangles within `radius` (box) of p whose normal faces the same way
  // as `normal` (positive dot product): keeps points on their own sheet where the surface is
  // thinner than the spacing (a closest-point jump to the other side would fold the weave).
  // Falls back to closestPoint when no such triangle is near or `normal` is zero.
  Eigen::Vector3d closestPointFacing(const Eigen::Vector3d& p, const Eigen::Vector3d& normal,
                                     double radius) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace weft::auto_graph_detail
