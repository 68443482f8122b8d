// Label legibility check (weft/fab/fab.hpp countLabelCollisions): the glyph ink boxes that cairo
// reports for every text mark of a placed piece, tested against the other text marks' boxes,
// the piece's holes/dots and scored lines, and its cut line. Boxes are shrunk by 1 µm so that
// boxes that merely touch do not count. Sheet frame, mm; double arithmetic (a legibility
// check, not an exactness one).
#include <algorithm>
#include <cmath>

#include "fab_internal.hpp"

namespace weft::fab {

namespace {

constexpr double kShrink = 1e-3;

Polygon shrunk(const Polygon& q) {
  Vec2 c;
  for (const Vec2& v : q) c += v;
  c = c / (double)q.size();
  Polygon out;
  for (const Vec2& v : q) {
    const Vec2 d = v - c;
    const double n = d.norm();
    out.push_back(n > 2 * kShrink ? v - d * (kShrink / n) : c);
  }
  return out;
}

// Separating axis test for two convex polygons (counter-clockwise).
bool convexOverlap(const Polygon& a, const Polygon& b) {
  for (const Polygon* P : {&a, &b})
    for (size_t i = 0; i < P->size(); ++i) {
      const Vec2 e = (*P)[(i + 1) % P->size()] - (*P)[i];
      const Vec2 n(-e.y, e.x);
      double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
      for (const Vec2& v : a) amin = std::min(amin, dot(v, n)), amax = std::max(amax, dot(v, n));
      for (const Vec2& v : b) bmin = std::min(bmin, dot(v, n)), bmax = std::max(bmax, dot(v, n));
      if (amax <= bmin || bmax <= amin) return false;
    }
  return true;
}

bool segmentsCross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double o1 = cross(b - a, c - a), o2 = cross(b - a, d - a), o3 = cross(d - c, a - c), o4 = cross(d - c, b - c);
  return ((o1 > 0) != (o2 > 0)) && ((o3 > 0) != (o4 > 0)) && o1 != 0 && o2 != 0 && o3 != 0 && o4 != 0;
}

bool segmentHitsQuad(const Vec2& a, const Vec2& b, const Polygon& q) {
  if (pointInPolygon(a, q) || pointInPolygon(b, q)) return true;
  for (size_t i = 0; i < q.size(); ++i)
    if (segmentsCross(a, b, q[i], q[(i + 1) % q.size()])) return true;
  return false;
}

bool quadHitsCircle(const Polygon& q, const Vec2& c, double r) {
  if (pointInPolygon(c, q)) return true;
  for (size_t i = 0; i < q.size(); ++i)
    if (pointSegmentDistance(c, q[i], q[(i + 1) % q.size()]) < r) return true;
  return false;
}

}  // namespace

LabelCollisions countLabelCollisions(const std::vector<const Piece*>& pieces) {
  LabelCollisions out;
  for (const Piece* pp : pieces) {
    const Piece& p = *pp;
    std::vector<std::vector<Polygon>> boxes;
    std::vector<Box> bounds;
    for (const Mark& m : p.marks)
      if (m.shape == Mark::Shape::Text) {
        std::vector<Polygon> g = textMarkGlyphBoxes(m, p.place);
        for (Polygon& q : g) q = shrunk(q);
        Box b;
        for (const Polygon& q : g)
          for (const Vec2& v : q) b.add(v);
        boxes.push_back(std::move(g));
        bounds.push_back(b);
      }
    out.labels += (int)boxes.size();
    auto boxesMeet = [](const Box& a, const Box& b) {
      return a.xmin < b.xmax && b.xmin < a.xmax && a.ymin < b.ymax && b.ymin < a.ymax;
    };
    // text against text
    for (size_t i = 0; i < boxes.size(); ++i)
      for (size_t j = i + 1; j < boxes.size(); ++j) {
        if (!boxesMeet(bounds[i], bounds[j])) continue;
        bool hit = false;
        for (const Polygon& a : boxes[i])
          for (const Polygon& b : boxes[j]) hit = hit || convexOverlap(a, b);
        out.withLabel += hit;
      }
    // text against holes/dots and scored lines
    for (size_t i = 0; i < boxes.size(); ++i)
      for (const Mark& m : p.marks) {
        bool hit = false;
        if (m.shape == Mark::Shape::Circle) {
          const Vec2 c = p.place.apply(m.center);
          for (const Polygon& q : boxes[i]) hit = hit || quadHitsCircle(q, c, m.radius);
        } else if (m.shape == Mark::Shape::Path) {
          std::vector<Vec2> pts;
          for (const Vec2& v : m.points) pts.push_back(p.place.apply(v));
          if (m.closed && !pts.empty()) pts.push_back(pts.front());
          for (size_t k = 0; k + 1 < pts.size() && !hit; ++k)
            for (const Polygon& q : boxes[i]) hit = hit || segmentHitsQuad(pts[k], pts[k + 1], q);
        }
        out.withMark += hit;
      }
    // text against the cut line: every glyph box inside the outline, no outline edge through it
    const Polygon& cut = p.placedOutline;
    for (size_t i = 0; i < boxes.size(); ++i) {
      bool bad = false;
      for (const Polygon& q : boxes[i]) {
        for (const Vec2& v : q) bad = bad || !pointInPolygon(v, cut);
        if (bad) break;
        Box qb;
        for (const Vec2& v : q) qb.add(v);
        for (size_t k = 0; k < cut.size() && !bad; ++k) {
          const Vec2 &a = cut[k], &b = cut[(k + 1) % cut.size()];
          if (std::max(a.x, b.x) < qb.xmin || std::min(a.x, b.x) > qb.xmax || std::max(a.y, b.y) < qb.ymin ||
              std::min(a.y, b.y) > qb.ymax)
            continue;
          bad = segmentHitsQuad(a, b, q);
        }
        if (bad) break;
      }
      out.withCut += bad;
    }
  }
  return out;
}

}  // namespace weft::fab
