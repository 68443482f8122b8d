// Extraction of a field-aligned polygon mesh from a position field (Instant Meshes §6, "mesh
// extraction"), the second half of `weft graph --method field`.
//
// Model: every fine-mesh edge (i, j) is classified by the integer lattice offset between the
// lattice points o_i and o_j (position_field.hpp): offset 0 -> the same output vertex (union-find,
// most reliable edges first, never across an existing output edge), a unit lattice vector -> an
// output edge, anything else -> ignored. Output vertices are weighted averages of their cluster's
// lattice points. The graph is cleaned (spurious clusters, near-coincident vertices, vertices lying
// on an edge, quad diagonals, dangling edges), faces are the orbits of the rotation system (each
// vertex's neighbours sorted by angle in its tangent plane), orbits are split into simple cycles;
// small cycles become faces (triangulated for N = 6 by ear cuts nearest to 60 degrees, quads cut off
// beyond 5 sides for N = 4), large ones are holes: kept as the surface boundary where they run
// along the target's boundary, filled otherwise. Vertices of valence 2 inside the surface are
// removed, and only the largest edge-connected component is kept.
//
// Units: model units. Invariants of the result: faces are simple cycles of >= 3 distinct vertices,
// consistently oriented (counter-clockwise about the field normals), every edge has one or two
// faces, no interior vertex of valence < 3, one edge-connected component, no unused vertex.
// Vertices are not yet projected onto the target (the caller does that).
#pragma once
#include <vector>

#include "position_field.hpp"
#include "weft/auto_graph.hpp"

namespace weft::graph {

struct LatticeExtractionOptions {
  int N = 6;                 // 6: triangles, 4: quads
  double scale = 0.0;        // lattice edge length s, model units
  int maxFaceSize = 8;       // orbits up to this many sides become faces
  bool closedTarget = true;  // fill every hole (no boundary on the target)
};

struct LatticeExtractionStats {
  int clusters = 0, spuriousClusters = 0, collapseConflicts = 0;
  int snapped = 0, diagonalsRemoved = 0, danglingRemoved = 0;
  int holesFilled = 0, boundaryLoops = 0, valenceTwoRemoved = 0, droppedFaces = 0;
};

// fine: the field mesh (level 0); q, o: per fine vertex direction and lattice point;
// onBoundary: per fine vertex, whether it lies on the target's boundary.
PolygonMesh extractLatticeMesh(const FieldGraph& fine, const std::vector<Vec3>& q,
                               const std::vector<Vec3>& o, const std::vector<bool>& onBoundary,
                               const LatticeExtractionOptions& opt, std::vector<Vec3>* normals = nullptr,
                               LatticeExtractionStats* stats = nullptr);

}  // namespace weft::graph
