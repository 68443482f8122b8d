// Smooth N-direction fields on a triangle mesh (N = 6: triaxial weaves, N = 4: biaxial), after
// Knöppel, Crane, Pinkall and Schröder, "Globally optimal direction fields" (SIGGRAPH 2013).
//
// Representation: per vertex a unit normal and a tangent basis; an N-direction field is one
// complex number u_i per vertex whose argument is N times the angle of any of its N directions.
// The discrete Levi-Civita connection transports a tangent vector along edge ij by the rotation
// rho_ij that maps the edge's direction in i's tangent plane onto its direction in j's plane. The
// smoothness energy is E(u) = sum_ij w_ij |u_j - e^{i N rho_ij} u_i|^2 (cotangent weights,
// clamped > 0); the smoothest unit field is the smallest eigenvector of (A, M), M the lumped
// vertex areas, found by inverse power iteration on one sparse Cholesky factor. Alignment
// (curvature, a direction) solves (A + s M) u = M q for a target field q; boundary alignment fixes
// u on the boundary vertices (one family along the boundary) and solves the interior.
// Placed singularities change the connection by a co-exact correction (one face-Laplacian solve)
// that adds the holonomy 2 pi k / N at each chosen face and removes the same total smoothly
// elsewhere, then the smoothest field of the corrected connection is computed as above.
//
// Singularity index of a face (units of 1/N): (sum over its edges of the wrapped jump
// arg(u_j) - arg(u_i) - N rho_ij, plus N times the face's holonomy) / 2 pi. On a closed mesh the
// indices sum to N chi (Poincaré-Hopf). Units: model units; angles in radians.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft {

// A singularity the user places: a point on (or near) the target and the valence of the weave's
// hole there (N = 6: 5 -> index +1, 7 -> index -1; N = 4: 3 -> +1, 5 -> -1; index = N - valence).
struct PlacedSingularity {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  int valence = 0;
  long line = 0;  // source line (for messages), 0 if made in memory
};

// A singularity of a computed field.
struct FieldSingularity {
  int face = -1;                  // face of the target mesh
  Eigen::Vector3d position;       // its centroid
  int index = 0;                  // units of 1/N: +1 => valence 5 (N = 6) or 3 (N = 4)
};

struct DirectionFieldOptions {
  int N = 6;  // 6 (triaxial) or 4 (biaxial); any N >= 1 works
  enum class Align { None, Curvature, Boundary, Direction } align = Align::None;
  // Alignment strength (Curvature, Direction): the target field is smoothed over a length of
  // about 0.1 * bbox diagonal / sqrt(alignWeight); 0 = smoothest field, large = follow the
  // target closely. Boundary alignment is a hard constraint and ignores it.
  double alignWeight = 1.0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // Align::Direction (projected per vertex)
  std::vector<PlacedSingularity> placed;                 // prescribed singularities
  // Unit refinement (proximal descent on the energy of the unit field, after the linear solve):
  // at most this many solves; stiffness s in units of 1 / (mean edge)^2 (smaller = more global).
  int unitIterations = 20;
  double unitStiffness = 0.1;
  // Meshes with more than 2 x coarseVertices vertices: the field is solved on an edge-collapse
  // decimation to about coarseVertices vertices, carried over by closest points and smoothed by
  // fineSweeps Gauss-Seidel sweeps of the unit energy on the full mesh (placed singularities
  // are then imposed on the coarse level only). 0 = always solve on the full mesh.
  int coarseVertices = 12000;
  int fineSweeps = 10;
  int powerIterations = 30;   // inverse power iterations at most (Align::None; stops when converged)
};

struct DirectionField {
  int N = 6;
  std::vector<Eigen::Vector3d> dir;     // per target vertex: unit tangent, one of the N directions
  std::vector<Eigen::Vector3d> normal;  // per target vertex: unit normal
  std::vector<FieldSingularity> singularities;
  // E of the unit field (dimensionless: cotangent weights times squared unit-complex jumps).
  double smoothnessEnergy = 0.0;
  double seconds = 0.0;
  int linearSolves = 0, factorizations = 0;  // of the energy matrix (diagnostics)
};

// Computes the field. Throws InputError when the mesh cannot carry one (no faces) or a placed
// singularity has a valence that is not N-2, N-1, N+1 or N+2.
DirectionField computeDirectionField(const TriangleMesh& mesh, const DirectionFieldOptions& opt);

// The smoothness energy (as DirectionField::smoothnessEnergy) of any per-vertex direction field
// (#V tangent vectors, each one representative of its N directions; projected onto the tangent
// planes), and its singularities. For comparing fields implied by other constructions.
double directionFieldEnergy(const TriangleMesh& mesh, int N, const std::vector<Eigen::Vector3d>& dir,
                            std::vector<FieldSingularity>* singularities = nullptr);

// Reads a singularities file: one "x y z valence" per line; '#' comments and blank lines
// ignored. Throws InputError "FILE:LINE: ..." on a malformed line, non-finite coordinates or a
// valence outside N-2..N+2 (or equal to N).
std::vector<PlacedSingularity> readPlacedSingularities(const std::string& path, int N);
std::vector<PlacedSingularity> parsePlacedSingularities(const std::string& text,
                                                        const std::string& name, int N);

// "none" | "curvature" | "boundary" | "direction" (throws InputError naming `flag` otherwise).
DirectionFieldOptions::Align parseFieldAlign(const std::string& text, const std::string& flag = "--align");
const char* fieldAlignName(DirectionFieldOptions::Align align);

}  // namespace weft
