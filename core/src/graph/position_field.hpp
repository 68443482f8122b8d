// Position field of a field-aligned remesh (Instant Meshes: Jakob, Tarini, Panozzo and
// Sorkine-Hornung, SIGGRAPH Asia 2015, sections 4-5), the lattice half of `weft graph --method field`.
//
// Model: every vertex i of a fine triangle mesh (edges ~ spacing / 8) carries a unit tangent q_i
// (one of the N directions of an N-RoSy field, N = 6 or 4) and a point o_i in its tangent plane.
// o_i represents the local lattice o_i + s (a q_i + b t_i), a, b integers, with t_i = q_i rotated
// by 60 degrees about n_i (N = 6: hexagonal lattice, equilateral triangles of side s) or by 90
// degrees (N = 4: square lattice of side s). The field is smooth when neighbouring lattices agree
// up to an integer translation ("compat": the pair of lattice points of i and j that are closest
// near the middle of the edge); it is relaxed by Gauss-Seidel sweeps on a multiresolution
// hierarchy of greedy vertex-pair collapses, coarse to fine.
//
// Units: model units (s = lattice edge length). Invariants: |q_i| = 1, q_i . n_i = 0, and o_i is
// the point of its own lattice nearest to the vertex position p_i (so |o_i - p_i| <= s / sqrt 3).
#pragma once
#include <Eigen/Core>
#include <utility>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft::graph {

using Vec3 = Eigen::Vector3d;
using Vec2i = Eigen::Vector2i;

// The vertex graph of a triangle mesh with what the fields need; adjacency in CSR form.
struct FieldGraph {
  std::vector<Vec3> V, N;          // positions, unit vertex normals
  std::vector<double> area;        // vertex areas (a third of the incident triangles')
  std::vector<int> adjStart, adj;  // neighbours of i: adj[adjStart[i] .. adjStart[i+1])
  std::vector<double> weight;      // per adjacency entry
  // Optional per-vertex lattice edge length relative to the field's scale (lattice_scale.hpp);
  // empty = 1 everywhere.
  std::vector<double> relScale;
  int size() const { return static_cast<int>(V.size()); }
  double scaleAt(int i, double s) const { return relScale.empty() ? s : s * relScale[i]; }
};

FieldGraph buildFieldGraph(const TriangleMesh& mesh);

// levels[0] is the input; parent[l][i] is the level-(l+1) vertex that level-l vertex i collapsed
// into (each parent has one or two children).
struct FieldHierarchy {
  std::vector<FieldGraph> levels;
  std::vector<std::vector<int>> parent;
};

FieldHierarchy buildHierarchy(FieldGraph fine, int coarsestSize = 16);

// --- lattice arithmetic (N = 4 or 6) ---------------------------------------------------------

// q rotated by `angle` radians about the unit normal n (q tangent).
Vec3 rotateTangent(const Vec3& q, const Vec3& n, double angle);
// The second lattice axis: q rotated by 60 degrees (N = 6) or 90 degrees (N = 4).
Vec3 secondAxis(int N, const Vec3& q, const Vec3& n);
// Representatives (a of q0's N directions, b of q1's) that are closest: a . b maximal.
std::pair<Vec3, Vec3> compatOrientation(int N, const Vec3& q0, const Vec3& n0, const Vec3& q1,
                                        const Vec3& n1);
// The representative of q1's N directions closest to q0 (q0 and q1 tangent at their own normals).
Vec3 alignDirection(int N, const Vec3& q0, const Vec3& n0, const Vec3& q1, const Vec3& n1);
// Integer coordinates of the lattice (o, q, n, s) point nearest to p (p near the tangent plane).
Vec2i latticeRoundIndex(int N, const Vec3& o, const Vec3& q, const Vec3& n, const Vec3& p, double s);
Vec3 latticePoint(int N, const Vec3& o, const Vec3& q, const Vec3& n, const Vec2i& k, double s);
// Point of the two tangent planes' intersection closest to both p0 and p1.
Vec3 middlePoint(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1);

// The closest pair of lattice points of two neighbouring vertices (q1 already aligned to q0),
// searched among the four corners of each lattice's cell that contains the edge's middle point.
struct LatticePair {
  Vec2i k0, k1;        // integer coordinates in each vertex's own lattice
  Vec3 x0, x1;         // the points
  double error = 0.0;  // |x0 - x1|^2
};
// s0, s1: the two lattices' edge lengths.
LatticePair compatPosition(int N, const Vec3& p0, const Vec3& n0, const Vec3& q0, const Vec3& o0,
                           const Vec3& p1, const Vec3& n1, const Vec3& q1, const Vec3& o1, double s0,
                           double s1);

// --- fields ------------------------------------------------------------------------------------

// The coarsest level whose mean edge length is at most `edge` (0 if none is that fine).
int levelForEdgeLength(const FieldHierarchy& h, double edge);

// Directions on levels `from` .. top: q (per level-`from` vertex) projected and normalised, then
// each coarser vertex the area-weighted sum of its children's aligned directions. Result[l] is
// empty for l < from.
std::vector<std::vector<Vec3>> restrictDirections(const FieldHierarchy& h, const std::vector<Vec3>& q,
                                                  int N, int from = 0);

struct PositionFieldOptions {
  int N = 6;               // 6: hexagonal lattice (triangles), 4: square lattice (quads)
  double scale = 0.0;      // lattice edge length s, model units (> 0)
  int sweepsPerLevel = 8;  // Gauss-Seidel sweeps on each hierarchy level
  int fineSweeps = 16;     // extra sweeps on the finest level
};

// Solves the position field for the directions Q (restrictDirections) on levels top .. `finest`.
// Returns o per vertex of level `finest`.
std::vector<Vec3> solvePositionField(const FieldHierarchy& h, const std::vector<std::vector<Vec3>>& Q,
                                     const PositionFieldOptions& opt, int finest = 0);

}  // namespace weft::graph
