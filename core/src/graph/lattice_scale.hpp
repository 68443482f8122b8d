// Lattice spacing that varies with the surface's curvature (conformal prescription of curvature:
// Ben-Chen, Gotsman and Bunin 2008, "Conformal flattening by curvature prescription and metric
// scaling"), so that the field-aligned lattice needs no dislocations (5-7 pairs) where a lattice
// of constant spacing cannot fit, e.g. the inner and outer rims of a torus.
//
// Model: find u per vertex such that the metric e^{2u} g is flat except for cones at the direction
// field's singularities (cone angle deficit 2 pi k / N for index k / N): L u = cone - K, with L the
// cotangent Laplacian and K the angle defects; boundary vertices share the remainder uniformly (a
// free boundary), so the right-hand side sums to zero. A regular lattice in the flat metric has,
// on the surface, edge length proportional to e^{-u}. Returned per vertex: that factor, blended
// (exponent `strength` in [0, 1]), clamped to [1 / maxRatio, maxRatio] and normalised so that the
// number of lattice vertices stays that of the uniform lattice (area mean of 1 / r^2 equal 1).
//
// Units: dimensionless factors multiplying the lattice edge length.
#pragma once
#include <vector>

#include "weft/graph/direction_field.hpp"
#include "weft/mesh_io.hpp"

namespace weft::graph {

struct LatticeScaleOptions {
  double strength = 1.0;  // 0: uniform spacing, 1: the full conformal factor
  double maxRatio = 3.0;  // largest factor (and 1 / smallest) before normalisation
};

std::vector<double> conformalLatticeScale(const TriangleMesh& mesh, const std::vector<FieldSingularity>& cones,
                                          int N, const LatticeScaleOptions& opt = {});

}  // namespace weft::graph
