// Automatic weaving topology graphs on a target surface (`weft graph`, the GUI and `weft demo`).
//
// Triaxial: the target is remeshed to near-equilateral triangles of edge ~ spacing (CGAL isotropic
// remeshing, projected onto the target), and the graph is the medial graph of that mesh: one node
// at each mesh-edge midpoint, joined in cyclic order around every face. Interior nodes have
// valence 4, boundary nodes valence 2; ribbons run straight through the nodes (kagome weave) and
// the mesh vertices of valence != 6 become the weave's singularities (pentagons, heptagons...).
// Biaxial: the remeshed triangles are paired into rhombi along a smoothed line field, the
// quad-dominant result gets one Catmull-Clark-style split (quad -> 4 quads, leftover triangle ->
// 3 quads), the quads are relaxed towards squares on the target, and the graph is the medial
// graph of that all-quad mesh (singularities: quad-mesh vertices of valence != 4).
//
// Units: model units throughout. Invariants of the returned graph: every node lies on the target
// (closest-point projection), it passed validateAndMergeGraph, interior valence 4, boundary
// valence 2, it traces into a RibbonNetwork; graph edges (crossing to crossing along a ribbon) are
// ~ spacing / 2 for both patterns.
#pragma once
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "weft/graph/direction_field.hpp"
#include "weft/mesh_io.hpp"

namespace weft {

enum class WeavePattern { Triaxial, Biaxial };

// Parses "triaxial" / "biaxial" (throws InputError naming `flag` otherwise).
WeavePattern parseWeavePattern(const std::string& text, const std::string& flag = "--pattern");
const char* weavePatternName(WeavePattern pattern);

// How the base mesh is made: Isotropic = CGAL isotropic remeshing (above); FieldAligned = a mesh
// aligned to a smooth N-direction field (weft/graph/direction_field.hpp) with few singularities:
// an Instant-Meshes position field (lattice spacing scaled by the conformal factor) on the target
// refined to ~8 vertices per lattice edge, and the extracted triangle / quad mesh (src/graph/).
enum class GraphMethod { Isotropic, FieldAligned };
// Parses "isotropic" / "field" (throws InputError naming `flag` otherwise).
GraphMethod parseGraphMethod(const std::string& text, const std::string& flag = "--method");
const char* graphMethodName(GraphMethod method);

struct AutoGraphOptions {
  WeavePattern pattern = WeavePattern::Triaxial;
  GraphMethod method = GraphMethod::Isotropic;
  // FieldAligned: the direction field's options (alignment, placed singularities); its N is set
  // from the pattern (6 triaxial, 4 biaxial).
  DirectionFieldOptions field;
  // Target edge length L of the remeshed triangle mesh, model units (> 0). Graph edges come out
  // at about L/2 (medial edges join edge midpoints). For biaxial the triangles are remeshed at
  // sqrt(2) L so that the final quads (side ~ L/sqrt(2)) also give graph edges ~ L/2.
  double spacing = 0.0;
  int remeshIterations = 6;       // CGAL isotropic remeshing iterations
  int quadRelaxIterations = 40;   // biaxial: square-fitting relaxation sweeps (0 = none)
  long maxCrossings = 200000;     // refuse spacings that would give more crossings than this
  // > 0: aim at this many crossings; `spacing` is then estimated from the target's area and
  // corrected by up to two re-runs (within ~3 %). 0: use `spacing` as given.
  long targetCrossings = 0;
  int fieldResolution = 8;        // field-aligned: fine-mesh edges per lattice edge
  // Field-aligned: how much the lattice spacing follows the conformal factor that flattens the
  // surface (0 = constant spacing, more dislocations on curved surfaces; 1 = fully conformal).
  double conformalScale = 1.0;
  int fieldRelaxIterations = 3;   // field-aligned: tangential smoothing sweeps of the extracted mesh
  // Field-aligned: spacings tried (the given one, then +-1.5 %, +-3 %, +-4.5 %) for the fewest
  // singular holes; 1 = only the given spacing.
  int fieldSpacingTrials = 5;
  std::string sourceName = "target";  // file name used in error messages
};

struct AutoGraphStats {
  // The base mesh whose medial graph is the weave: triangles (triaxial) or quads (biaxial).
  int baseVertices = 0, baseEdges = 0, baseFaces = 0;
  int remeshedVertices = 0, remeshedFaces = 0;  // the isotropic triangle remesh
  int eulerCharacteristic = 0;  // V - E + F of the base mesh
  int boundaryLoops = 0;
  // Base-mesh vertices whose valence differs from the regular one (interior 6 / boundary 4 for
  // triangles, interior 4 / boundary 3 for quads), plus faces that are not triangles / quads
  // (irregularFaces; only the field-aligned biaxial mesh has them): the weave's singularities.
  int singularities = 0;
  int interiorSingularities = 0;  // the same without boundary vertices
  int irregularFaces = 0;
  // Sum over base vertices of (regular - valence), plus over faces (regular size - size) times
  // 2 (triangles) or 1 (quads); equals 6 chi (triangles) or 4 chi (quads).
  int valenceDefectSum = 0;
  std::vector<int> interiorValenceHistogram;  // index = valence
  std::vector<int> boundaryValenceHistogram;
  int unpairedTriangles = 0;   // biaxial: triangles left over by the rhombus pairing
  // The graph traced by RibbonNetwork::build (done here as a check).
  int crossings = 0, ribbons = 0, closedRibbons = 0, openRibbons = 0, overUnderConflicts = 0;
  // Crossings whose four edges are far from one plane (> 45 degrees from the surface normal);
  // tracing and over/under alternation are unreliable there. 0 on well-resolved surfaces.
  int distortedCrossings = 0;
  double medianGraphEdge = 0.0;
  double maxProjectionDistance = 0.0;  // largest node displacement by the projection
  double seconds = 0.0, remeshSeconds = 0.0;
  // Field-aligned method: fine mesh size, time in field + position field, extraction repairs.
  int fieldVertices = 0;
  int fieldSingularities = 0;  // of the direction field
  double fieldSeconds = 0.0;
  int filledHoles = 0, droppedFaces = 0;
  double spacing = 0.0;  // the spacing used (differs from the option with targetCrossings)
  int spacingRounds = 1;
};

// A polygon mesh (faces as vertex cycles, consistently oriented) on the target.
struct PolygonMesh {
  Eigen::MatrixX3d V;                   // #V by 3
  std::vector<std::vector<int>> faces;  // each a cycle of >= 3 vertex indices
};

struct AutoGraphResult {
  WeaveGraph graph;   // validated (validateAndMergeGraph), ready for RibbonNetwork::build
  PolygonMesh base;   // the mesh whose medial graph `graph` is
  AutoGraphStats stats;
};

// Generates the weave graph on `target`. Throws InputError (with options.sourceName) when the
// target cannot be used (not a manifold surface, several components, spacing out of range).
AutoGraphResult generateWeaveGraph(const TriangleMesh& target, const AutoGraphOptions& options);

// First estimate of the spacing L that gives `crossings` crossings on the target (from its area,
// assuming a regular lattice: 2 sqrt3 A / L^2 triaxial, 4 A / L^2 biaxial).
double spacingForCrossings(const TriangleMesh& target, WeavePattern pattern, long crossings);

// Medial graph of a polygon mesh: a node at each edge midpoint (positions as given, unprojected),
// nodes joined in cyclic order around each face. Node i belongs to mesh edge edgeVertices[i].
WeaveGraph medialGraph(const PolygonMesh& mesh, std::vector<std::array<int, 2>>* edgeVertices = nullptr);

// Vertex valences (number of incident edges) and boundary flags of a polygon mesh.
void polygonMeshValences(const PolygonMesh& mesh, std::vector<int>& valence,
                         std::vector<bool>& onBoundary);

}  // namespace weft
