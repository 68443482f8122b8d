// Edge-collapse decimation of a triangle mesh (internal to weft_core): the coarse level on which
// large targets get their direction field (direction_field.cpp). CGAL's
// Surface_mesh_simplification with the shortest-edge cost and midpoint placement (cheap; the
// field needs a well-spread coarse sampling, not a faithful shape) and the link condition, so the
// topology (genus, boundaries) is kept. Units: those of the mesh.
#pragma once
#include "weft/mesh_io.hpp"

namespace weft::detail {

// About `targetVertices` vertices (fewer collapses where the link condition refuses them). Returns
// the input unchanged if it has no more vertices than that, or if CGAL cannot read it as a
// manifold surface mesh.
TriangleMesh decimateMesh(const TriangleMesh& mesh, int targetVertices);

}  // namespace weft::detail
