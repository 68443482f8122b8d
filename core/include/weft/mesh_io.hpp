// OBJ readers for target surfaces (v/f) and weaving topology graphs (v/l), with the validation of
// DESIGN.md §6/§8. Every problem throws weft::InputError naming the file, the line and the issue.
// Units: model units, as stored in the file.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace weft {

// A triangle mesh. V is #V by 3, F is #F by 3 (0-based vertex indices).
struct TriangleMesh {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
};

// A weaving topology graph: nodes (crossings or free ends) and undirected edges.
struct WeaveGraph {
  std::vector<Eigen::Vector3d> nodes;
  std::vector<std::array<int, 2>> edges;
  std::vector<long> edgeLines;  // source line of each edge (for messages); may be empty
};

// Reads v/f (polygons fan-triangulated; vt/vn/g/o/s/usemtl/mtllib ignored). Rejects: missing or
// unreadable files, directories, binary content, NaN/inf coordinates, out-of-range indices,
// degenerate (repeated-index) faces, meshes without faces, lines over 1 MiB.
TriangleMesh readSurfaceObj(const std::string& path);

// Reads v/l (indices may be written as floats, "l 3.0 1.0"; polylines "l a b c" give a-b, b-c).
// Then validates: duplicate nodes within 1e-6 of the nodes' bounding-box diagonal merged, no self-loops, no zero-length edges,
// no duplicate edges, valence 1..4, connected, at least one crossing (valence >= 2).
WeaveGraph readGraphObj(const std::string& path);

// The same readers on bytes already in memory (`name` is used in messages; for fuzzing and tests).
TriangleMesh parseSurfaceObj(const std::string& bytes, const std::string& name);
WeaveGraph parseGraphObj(const std::string& bytes, const std::string& name);

// Validation used by readGraphObj, also for graphs made in memory (file = name used in messages).
// Nodes closer than mergeTolerance x the nodes' bounding-box diagonal are merged (unit-free).
void validateAndMergeGraph(WeaveGraph& graph, const std::string& file, double mergeTolerance = 1e-6);

// Writes a graph as OBJ v/l lines (atomically: temporary file then rename).
void writeGraphObj(const WeaveGraph& graph, const std::string& path);
// Writes a triangle mesh as OBJ v/f lines (atomically).
void writeSurfaceObj(const TriangleMesh& mesh, const std::string& path);

// "" for an edge-manifold mesh whose every vertex has one fan of faces, else what is wrong
// ("non-manifold vertex 17 (2 separate fans of faces meet there)").
std::string nonManifoldProblem(const TriangleMesh& mesh);

// Axis-aligned bounding-box diagonal of a point set (#P by 3).
double boundingBoxDiagonal(const Eigen::MatrixX3d& P);

}  // namespace weft
