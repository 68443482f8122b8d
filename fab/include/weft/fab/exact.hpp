// Exact geometric predicates for fabrication, backed by CGAL (implemented in exact_cgal.cpp, the
// one translation unit of weft_fab that includes CGAL).
//
// Inputs are double coordinates in mm, taken as exact rationals: a verdict here is a statement
// about the very numbers that are written to the SVG/PDF files, free of rounding.
#pragma once
#include <vector>

#include "weft/fab/geometry.hpp"

namespace weft::fab {

// True iff the loop is a simple polygon (no repeated vertex, no two edges meeting except
// consecutive ones at their shared vertex), decided with exact predicates.
bool isSimplePolygon(const Polygon& poly);

// The no-fit polygon of `moving` around `fixed`: fixed ⊕ (−moving), i.e. the set of translations
// of `moving` (from its own origin) at which the two interiors meet. Computed exactly with CGAL's
// reduced-convolution Minkowski sum and rounded to doubles. Both inputs must be simple; holes of
// the result are pockets where `moving` fits inside a concavity of `fixed`.
struct PolygonWithHoles {
  Polygon outer;
  std::vector<Polygon> holes;
};
PolygonWithHoles noFitPolygon(const Polygon& fixed, const Polygon& moving);

// True iff the closed regions bounded by the simple polygons a and b are at Euclidean distance
// >= d (so neither overlaps nor contains the other), decided in exact rational arithmetic.
bool separatedAtLeast(const Polygon& a, const Polygon& b, double d);

// Exact squared distance between the boundaries of two polygons, rounded to double at the end
// (for reports; `separatedAtLeast` is the exact verdict). Returns 0 when they intersect.
double boundaryDistance(const Polygon& a, const Polygon& b, double searchRadius);

// The outline grown by d >= 0 (kerf compensation): the Minkowski sum with a regular `sides`-gon
// circumscribing the disc of radius d, so every point of the result is at least d and at most
// d / cos(pi / sides) from `outline`; counter-clockwise. hadHoles (if given) tells whether the
// sum closed a gap of the outline into a hole (the outline came within 2d of itself); only the
// outer boundary is returned.
Polygon grownOutline(const Polygon& outline, double d, int sides = 32, bool* hadHoles = nullptr);
constexpr int kKerfSides = 32;

}  // namespace weft::fab
