// Kerf compensation (declared in weft/fab/exact.hpp): an outline grown by a distance d as the
// Minkowski sum with a regular polygon circumscribing the disc of radius d (CGAL's reduced
// convolution, exact constructions, rounded to doubles once at the end). Every point of the
// result is at distance >= d from the input and at most d / cos(pi / n) away (n = 32 sides:
// 0.5 % of d over), so a laser beam of width 2d that follows it leaves the part at its design
// size. Millimetres.
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/minkowski_sum_2.h>

#include <algorithm>
#include <cmath>

#include "weft/fab/exact.hpp"

namespace weft::fab {

Polygon grownOutline(const Polygon& outline, double d, int sides, bool* hadHoles) {
  using Ek = CGAL::Exact_predicates_exact_constructions_kernel;
  if (hadHoles) *hadHoles = false;
  if (!(d > 0) || outline.size() < 3) return outline;
  CGAL::Polygon_2<Ek> a, disc;
  for (const Vec2& v : outline) a.push_back(Ek::Point_2(v.x, v.y));
  if (a.is_clockwise_oriented()) a.reverse_orientation();
  const double R = d / std::cos(M_PI / sides);
  for (int k = 0; k < sides; ++k) {
    const double t = 2 * M_PI * (k + 0.5) / sides;
    disc.push_back(Ek::Point_2(R * std::cos(t), R * std::sin(t)));
  }
  const CGAL::Polygon_with_holes_2<Ek> sum = CGAL::minkowski_sum_2(a, disc);
  if (hadHoles) *hadHoles = sum.number_of_holes() > 0;
  Polygon out;
  out.reserve(sum.outer_boundary().size());
  for (auto it = sum.outer_boundary().vertices_begin(); it != sum.outer_boundary().vertices_end(); ++it)
    out.push_back({CGAL::to_double(it->x()), CGAL::to_double(it->y())});
  if (signedArea(out) < 0) std::reverse(out.begin(), out.end());
  return out;
}

}  // namespace weft::fab
