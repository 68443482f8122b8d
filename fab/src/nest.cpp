// True-shape nesting of ribbon pieces onto sheets (the approach of Packaide: no-fit polygons
// from exact Minkowski sums, candidate positions on their boundaries), tuned for long, thin,
// concave strips. Millimetres; sheet origin at the lower-left corner.
//
// Each piece is nested by its nesting shape (outline grown by >= spacing/2, simplified), so two
// shapes with disjoint interiors keep the outlines at least `spacing` apart. For a piece B at an
// orientation, the feasible translations in a container (the sheet minus the margin, possibly
// narrowed, see below) are the inner-fit rectangle minus the union of the no-fit polygons
// NFP(A_i, B) of the pieces already there. Candidates are the vertices of that region: rectangle
// corners, NFP vertices (also of NFP holes: pockets inside a concave neighbour), NFP/rectangle
// and NFP/NFP edge intersections. Each is tested against the NFPs (double arithmetic, with a
// 1e-7 mm tolerance that the 1e-3 mm growth of the shapes absorbs) and scored; the best are
// verified exactly (CGAL, true outlines, distance >= spacing, inside the margin) before one is
// committed.
//
// Orientations: the piece's best-fit angle turned so that its long side lies along the sheet's
// long side, then stepped rotations 360/N apart. NFPs depend only on the two pieces and their
// relative rotation, so they are cached per unordered pair and relative step and rotated
// (quarter turns exactly) or negated (NFP(B, A) = -NFP(A, B)) on use; missing ones are computed
// in parallel (TBB).
//
// Layout trials share that cache: a "gravity" score (lowest centroid of the piece, then
// leftmost: bottom-left fill, which lays strips into the concavities of their neighbours) in
// containers of the full usable width and of narrower widths (strip packing with a fixed width:
// the height is what grows), the used-box score (area of the bounding box of everything on
// the sheet) and the skyline-waste score (area left empty under the piece, down to the top
// envelope of the placed shapes: the stacking move). Pieces go in decreasing area (or breadth,
// or slightly perturbed orders), first fit over the open sheets; the trial plan is a fixed
// list, followed by jostle passes (the best trial again, pieces in the previous layout's height
// order, top first). The trial with the fewest sheets, then the smallest total used box, is
// kept; a compaction pass then moves the pieces that define the used box to spots that shrink
// it (exact checks again). Past the wall budget, the remaining pieces of the first trial are
// shelf packed by bounding boxes (always valid, less dense); later trials run only while the
//
// Files: nest_internal.hpp (data and the Nester), nest_nfp.cpp (NFP cache), nest_candidates.cpp
// (candidate positions, scores, exact verification), nest_search.cpp (trials, jostle, local
// search, compaction); this file: the orientations of a piece, the entry points.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>

#include "nest_internal.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab::detail {
namespace nesting {

// Lower and upper envelope of o.shape on vertical lines kProfileStep apart (every edge fills
// the samples within its x range, so the cost is the shape's x extent / step per side).
void envelopes(Orient& o) {
  const Box& b = o.shapeBox;
  const size_t n = (size_t)std::ceil(b.width() / kProfileStep) + 1;
  o.bottom.assign(n, INFINITY);
  o.top.assign(n, -INFINITY);
  const Polygon& P = o.shape;
  for (size_t i = 0, m = P.size(); i < m; ++i) {
    const Vec2 &a = P[i], &c = P[(i + 1) % m];
    const double x0 = std::min(a.x, c.x), x1 = std::max(a.x, c.x);
    const long k0 = std::max(0L, (long)std::ceil((x0 - b.xmin) / kProfileStep));
    const long k1 = std::min((long)n - 1, (long)std::floor((x1 - b.xmin) / kProfileStep));
    for (long k = k0; k <= k1; ++k) {
      const double x = b.xmin + k * kProfileStep;
      const double y = x1 - x0 > 1e-12 ? a.y + (x - a.x) * (c.y - a.y) / (c.x - a.x) : std::min(a.y, c.y);
      const double yhi = x1 - x0 > 1e-12 ? y : std::max(a.y, c.y);
      o.bottom[k] = std::min(o.bottom[k], (float)y);
      o.top[k] = std::max(o.top[k], (float)yhi);
    }
  }
  // Samples no edge reached (a vertical edge between two samples): take the neighbours'.
  for (size_t k = 0; k < n; ++k)
    if (!std::isfinite(o.bottom[k])) {
      o.bottom[k] = k > 0 ? o.bottom[k - 1] : (float)b.ymin;
      o.top[k] = k > 0 ? o.top[k - 1] : (float)b.ymax;
    }
}

double Nester::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
}

void Nester::buildOrients(int pi) {
  const Piece& p = m_res.pieces[pi];
  // Long side along the sheet's long side (only if it still fits the usable bed that way).
  double base = p.fitAngle;
  {
    Box b = rotatedBox(p.outline, base);
    const bool wide = b.width() >= b.height(), bedWide = m_o.bedWidth >= m_o.bedHeight;
    if (wide != bedWide && b.height() <= m_o.bedWidth - 2 * m_o.margin - 1e-6 &&
        b.width() <= m_o.bedHeight - 2 * m_o.margin - 1e-6)
      base += M_PI / 2;
  }
  const Polygon shape0 = rotated(p.nestShape, base);
  auto add = [&](double a, int step, Polygon shape) {
    Orient o;
    o.angle = a;
    o.step = step;
    o.shape = std::move(shape);
    o.outline = rotated(p.outline, a);
    o.shapeBox = boundingBox(o.shape);
    o.outlineBox = boundingBox(o.outline);
    o.centroid = centroidOf(o.shape);
    envelopes(o);
    m_orients[pi].push_back(std::move(o));
  };
  for (int k = 0; k < m_R; ++k) {
    Polygon s;
    s.reserve(shape0.size());
    for (const Vec2& v : shape0) s.push_back(rotStep(v, k, m_R));
    add(base + 2 * M_PI * k / m_R, k, std::move(s));
  }
  if (m_o.freeRotation) {
    Polygon hull = convexHull(p.nestShape);
    std::vector<std::pair<double, double>> scored;
    for (size_t i = 0; i < hull.size(); ++i) {
      Vec2 e = hull[(i + 1) % hull.size()] - hull[i];
      double a = -std::atan2(e.y, e.x);
      Box b = rotatedBox(hull, a);
      scored.push_back({b.width() * b.height(), a});
    }
    std::sort(scored.begin(), scored.end());
    for (size_t i = 0; i < std::min<size_t>(2, scored.size()); ++i)
      for (double a : {scored[i].second, scored[i].second + M_PI}) add(a, -1, rotated(p.nestShape, a));
  }
}

}  // namespace nesting

double processCpuSeconds() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return 0;
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void nestPieces(const FabOptions& o, FabResult& result, std::chrono::steady_clock::time_point start,
                double optionalWork) {
  nesting::Nester n(o, result, start, optionalWork);
  n.run();
}

void verifyLayout(FabResult& r) {
  using nesting::boxesOverlap;
  r.overlapsFound = r.offSheetFound = r.nonSimpleFound = 0;
  for (const Piece& p : r.pieces) {
    if (!isSimplePolygon(p.placedOutline)) ++r.nonSimpleFound;
    for (const Vec2& v : p.placedOutline)
      if (!(v.x >= r.margin && v.x <= r.bedWidth - r.margin && v.y >= r.margin && v.y <= r.bedHeight - r.margin)) {
        ++r.offSheetFound;
        break;
      }
  }
  for (const SheetInfo& s : r.sheets)
    for (size_t i = 0; i < s.pieces.size(); ++i)
      for (size_t j = i + 1; j < s.pieces.size(); ++j) {
        const Piece &a = r.pieces[s.pieces[i]], &b = r.pieces[s.pieces[j]];
        Box ba = boundingBox(a.placedOutline), bb = boundingBox(b.placedOutline);
        if (!boxesOverlap(ba, bb, r.spacing + 1)) continue;
        if (!separatedAtLeast(a.placedOutline, b.placedOutline, r.spacing)) ++r.overlapsFound;
      }
}


}  // namespace weft::fab::detail
