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
TriangleMesh remeshIsotropic(const TriangleMesh& target, double edgeLength, int iterations,
                             const std::string& sourceName);

// Closest points on a triangle mesh (CGAL AABB tree over its non-degenerate triangles).
class SurfaceProjector {
 public:
  explicit SurfaceProjector(const TriangleMesh& target);
  ~SurfaceProjector();
  SurfaceProjector(const SurfaceProjector&) = delete;
  SurfaceProjector& operator=(const SurfaceProjector&) = delete;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace weft::auto_graph_detail
