// Plane geometry for fabrication: 2D points, polylines, polygons and the operations the fab
// pipeline needs (planar ribbon centerlines, offset outlines, simplification, hulls, rigid motions).
//
// Units: millimetres everywhere in fab. Polygons are counter-clockwise vertex loops without a
// repeated closing vertex. Everything here is plain double arithmetic; the exact (CGAL-backed)
// predicates live in weft/fab/exact.hpp.
#pragma once
#include <cmath>
#include <vector>

namespace weft::fab {

struct Vec2 {
  double x = 0, y = 0;
  Vec2() = default;
  Vec2(double x_, double y_) : x(x_), y(y_) {}
  Vec2 operator+(const Vec2& o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(const Vec2& o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double s) const { return {x * s, y * s}; }
  Vec2 operator/(double s) const { return {x / s, y / s}; }
  Vec2 operator-() const { return {-x, -y}; }
  Vec2& operator+=(const Vec2& o) { x += o.x; y += o.y; return *this; }
  Vec2& operator-=(const Vec2& o) { x -= o.x; y -= o.y; return *this; }
  double norm() const { return std::hypot(x, y); }
};
inline double dot(const Vec2& a, const Vec2& b) { return a.x * b.x + a.y * b.y; }
inline double cross(const Vec2& a, const Vec2& b) { return a.x * b.y - a.y * b.x; }
inline Vec2 perpCcw(const Vec2& a) { return {-a.y, a.x}; }
inline Vec2 normalized(const Vec2& a) { double n = a.norm(); return n > 0 ? a / n : Vec2(1, 0); }

using Polygon = std::vector<Vec2>;   // closed loop, counter-clockwise, no repeated vertex
using Polyline = std::vector<Vec2>;  // open chain

struct Box {
  double xmin = INFINITY, ymin = INFINITY, xmax = -INFINITY, ymax = -INFINITY;
  // (comparisons, not std::fmin/fmax: those are library calls; a NaN coordinate is ignored
  // either way)
  void add(const Vec2& p) {
    xmin = p.x < xmin ? p.x : xmin; ymin = p.y < ymin ? p.y : ymin;
    xmax = p.x > xmax ? p.x : xmax; ymax = p.y > ymax ? p.y : ymax;
  }
  void add(const Box& b) { add(Vec2(b.xmin, b.ymin)); add(Vec2(b.xmax, b.ymax)); }
  double width() const { return xmax - xmin; }
  double height() const { return ymax - ymin; }
  bool empty() const { return xmin > xmax; }
};

// A rigid motion p -> R(angle) p + t.
struct Rigid2 {
  double angle = 0;
  Vec2 t;
  Vec2 apply(const Vec2& p) const {
    double c = std::cos(angle), s = std::sin(angle);
    return {c * p.x - s * p.y + t.x, s * p.x + c * p.y + t.y};
  }
  double applyAngle(double a) const { return a + angle; }
};

Box boundingBox(const std::vector<Vec2>& pts);
double signedArea(const Polygon& poly);  // > 0 for counter-clockwise
double polylineLength(const Polyline& pl);
Polygon transformed(const Polygon& poly, const Rigid2& m);
Polygon rotated(const Polygon& poly, double angle);
// Convex hull (Andrew's monotone chain), counter-clockwise.
Polygon convexHull(std::vector<Vec2> pts);
// Width and height of the axis-aligned box of `pts` rotated by `angle`.
Box rotatedBox(const std::vector<Vec2>& pts, double angle);
// Douglas-Peucker: indices of the kept vertices (always the first and the last).
std::vector<int> simplifyIndices(const Polyline& pl, double tolerance);
double pointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b);
// Even-odd point in polygon (boundary points are unspecified).
bool pointInPolygon(const Vec2& p, const Polygon& poly);

// Planar centerline of a chain of edges (reference-notes §9.2): heading += turning[k] before
// edge k, P[k+1] = P[k] + length[k] (cos, sin)(heading), starting at `start` with `heading0`.
Polyline integrateCenterline(const std::vector<double>& lengths, const std::vector<double>& turning,
                             Vec2 start = {0, 0}, double heading0 = 0);

// Outline of a strip around the centerline `c` (n >= 2 points) with half-width halfWidths[k] on
// edge k (n-1 values). Each side is the polyline of the edges' offset lines joined at their
// intersections (miter) so the strip is never narrower than its half-width; where the miter
// would reach beyond miterLimit * halfWidth the outer side gets a round join made of points on
// a polygon circumscribing the arc (again never inside the true offset); inner sides whose
// offset segments reverse (turn radius below the half-width) are trimmed to the envelope.
// capExtension > 0 extends both flat end caps outward along the end tangents by that length
// and makes them cover the disk of the half-width around the end points (used for conservative
// nesting shapes); capStart / capEnd >= 0 instead extend the start / end cap by exactly that
// length (a square cap shorter than the half-width). Returns a counter-clockwise polygon: left
// side forward, right side backward.
struct OffsetOptions {
  double miterLimit = 2.0;
  double roundStep = 0.26;  // radians per round-join step
  bool squareCapCoversDisk = false;
  double capStart = -1, capEnd = -1;  // mm, >= 0: square cap of this length (overrides the above)
};
Polygon offsetStrip(const Polyline& c, const std::vector<double>& halfWidths,
                    const OffsetOptions& options = {});

// Point at arclength s along a polyline with cumulative arclengths `cum` (cum[0] = 0), and the
// unit tangent there. s is clamped to [0, cum.back()].
Vec2 pointAtArclength(const Polyline& pl, const std::vector<double>& cum, double s, Vec2* tangent = nullptr);
std::vector<double> cumulativeLengths(const Polyline& pl);

}  // namespace weft::fab
