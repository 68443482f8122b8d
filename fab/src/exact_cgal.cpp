// CGAL-backed exact geometry for fab (declared in weft/fab/exact.hpp): simplicity of outlines,
// no-fit polygons by Minkowski sums (reduced convolution, exact constructions), and exact
// separation tests between placed pieces. This is the only weft_fab file that includes CGAL.
//
// Double inputs are exact rationals for CGAL; Epick gives exact predicates, Epeck exact
// constructions (needed by the Minkowski sum and by squared distances compared exactly).
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_2_algorithms.h>
#include <CGAL/minkowski_sum_2.h>
#include <CGAL/squared_distance_2.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "weft/fab/exact.hpp"

namespace weft::fab {

namespace {
using Ik = CGAL::Exact_predicates_inexact_constructions_kernel;
using Ek = CGAL::Exact_predicates_exact_constructions_kernel;

std::vector<Ik::Point_2> toIk(const Polygon& p) {
  std::vector<Ik::Point_2> out;
  out.reserve(p.size());
  for (const Vec2& v : p) out.emplace_back(v.x, v.y);
  return out;
}

CGAL::Polygon_2<Ek> toEk(const Polygon& p, double sign = 1) {
  CGAL::Polygon_2<Ek> out;
  for (const Vec2& v : p) out.push_back(Ek::Point_2(sign * v.x, sign * v.y));
  return out;
}

Polygon fromEk(const CGAL::Polygon_2<Ek>& p) {
  Polygon out;
  out.reserve(p.size());
  for (auto it = p.vertices_begin(); it != p.vertices_end(); ++it)
    out.push_back({CGAL::to_double(it->x()), CGAL::to_double(it->y())});
  return out;
}

struct Seg {
  Vec2 a, b;
  Box box;
};

std::vector<Seg> segmentsOf(const Polygon& p) {
  std::vector<Seg> s;
  s.reserve(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    Seg g{p[i], p[(i + 1) % p.size()], {}};
    g.box.add(g.a);
    g.box.add(g.b);
    s.push_back(g);
  }
  return s;
}

// Uniform grid over the segments of one polygon, to find the segment pairs whose boxes come
// within `reach` of each other (a conservative double filter: boxes are exact min/max values
// and the reach is padded, so no pair that matters exactly is ever skipped).
class SegmentGrid {
 public:
  SegmentGrid(const std::vector<Seg>& segs, double cell) : m_segs(segs), m_cell(cell) {
    for (const Seg& s : segs) m_box.add(s.box);
    m_nx = std::max(1, std::min(2048, (int)std::ceil(m_box.width() / m_cell) + 1));
    m_ny = std::max(1, std::min(2048, (int)std::ceil(m_box.height() / m_cell) + 1));
    m_cells.resize((size_t)m_nx * m_ny);
    for (size_t i = 0; i < segs.size(); ++i) {
      const Box& b = segs[i].box;
      int x0 = std::clamp((int)std::floor((b.xmin - m_box.xmin) / m_cell), 0, m_nx - 1);
      int x1 = std::clamp((int)std::floor((b.xmax - m_box.xmin) / m_cell), 0, m_nx - 1);
      int y0 = std::clamp((int)std::floor((b.ymin - m_box.ymin) / m_cell), 0, m_ny - 1);
      int y1 = std::clamp((int)std::floor((b.ymax - m_box.ymin) / m_cell), 0, m_ny - 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) m_cells[(size_t)y * m_nx + x].push_back((int)i);
    }
    m_stamp.assign(segs.size(), -1);
  }
  // Indices of the segments whose boxes come within `reach` of b.
  void query(const Box& b, double reach, int tag, std::vector<int>& out) {
    out.clear();
    if (b.xmin - reach > m_box.xmax || b.xmax + reach < m_box.xmin || b.ymin - reach > m_box.ymax ||
        b.ymax + reach < m_box.ymin)
      return;
    int x0 = std::clamp((int)std::floor((b.xmin - reach - m_box.xmin) / m_cell), 0, m_nx - 1);
    int x1 = std::clamp((int)std::floor((b.xmax + reach - m_box.xmin) / m_cell), 0, m_nx - 1);
    int y0 = std::clamp((int)std::floor((b.ymin - reach - m_box.ymin) / m_cell), 0, m_ny - 1);
    int y1 = std::clamp((int)std::floor((b.ymax + reach - m_box.ymin) / m_cell), 0, m_ny - 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        for (int i : m_cells[(size_t)y * m_nx + x]) {
          if (m_stamp[i] == tag) continue;
          m_stamp[i] = tag;
          const Box& o = m_segs[i].box;
          if (o.xmin > b.xmax + reach || o.xmax < b.xmin - reach || o.ymin > b.ymax + reach ||
              o.ymax < b.ymin - reach)
            continue;
          out.push_back(i);
        }
  }

 private:
  const std::vector<Seg>& m_segs;
  double m_cell;
  Box m_box;
  int m_nx = 1, m_ny = 1;
  std::vector<std::vector<int>> m_cells;
  std::vector<int> m_stamp;
};

double typicalCell(const std::vector<Seg>& s, double reach) {
  Box all;
  for (const Seg& g : s) all.add(g.box);
  double area = std::max(1e-9, all.width() * all.height());
  double cell = std::sqrt(area / std::max<size_t>(1, s.size())) * 2;
  return std::max({cell, reach, 1e-6});
}

bool insideExact(const Vec2& p, const Polygon& poly) {
  auto pts = toIk(poly);
  return CGAL::bounded_side_2(pts.begin(), pts.end(), Ik::Point_2(p.x, p.y), Ik()) != CGAL::ON_UNBOUNDED_SIDE;
}
}  // namespace

bool isSimplePolygon(const Polygon& poly) {
  if (poly.size() < 3) return false;
  for (const Vec2& v : poly)
    if (!std::isfinite(v.x) || !std::isfinite(v.y)) return false;
  auto pts = toIk(poly);
  return CGAL::is_simple_2(pts.begin(), pts.end(), Ik());
}

PolygonWithHoles noFitPolygon(const Polygon& fixed, const Polygon& moving) {
  CGAL::Polygon_2<Ek> a = toEk(fixed), b = toEk(moving, -1.0);
  if (a.is_clockwise_oriented()) a.reverse_orientation();
  if (b.is_clockwise_oriented()) b.reverse_orientation();
  CGAL::Polygon_with_holes_2<Ek> sum = CGAL::minkowski_sum_2(a, b);
  PolygonWithHoles out;
  out.outer = fromEk(sum.outer_boundary());
  for (auto h = sum.holes_begin(); h != sum.holes_end(); ++h) out.holes.push_back(fromEk(*h));
  return out;
}

bool separatedAtLeast(const Polygon& a, const Polygon& b, double d) {
  if (a.size() < 3 || b.size() < 3) return true;
  // Containment (a region inside the other without boundary contact).
  if (insideExact(a[0], b) || insideExact(b[0], a)) return false;
  std::vector<Seg> sa = segmentsOf(a), sb = segmentsOf(b);
  const double reach = d * (1 + 1e-9) + 1e-6;
  SegmentGrid grid(sb, typicalCell(sb, reach));
  const Ek::FT d2 = Ek::FT(d) * Ek::FT(d);
  std::vector<int> near;
  for (size_t i = 0; i < sa.size(); ++i) {
    grid.query(sa[i].box, reach, (int)i, near);
    if (near.empty()) continue;
    Ek::Segment_2 s1(Ek::Point_2(sa[i].a.x, sa[i].a.y), Ek::Point_2(sa[i].b.x, sa[i].b.y));
    for (int j : near) {
      Ek::Segment_2 s2(Ek::Point_2(sb[j].a.x, sb[j].a.y), Ek::Point_2(sb[j].b.x, sb[j].b.y));
      if (CGAL::squared_distance(s1, s2) < d2) return false;
    }
  }
  return true;
}

double boundaryDistance(const Polygon& a, const Polygon& b, double searchRadius) {
  std::vector<Seg> sa = segmentsOf(a), sb = segmentsOf(b);
  SegmentGrid grid(sb, typicalCell(sb, searchRadius));
  double best = INFINITY;
  std::vector<int> near;
  for (size_t i = 0; i < sa.size(); ++i) {
    grid.query(sa[i].box, searchRadius, (int)i, near);
    Ek::Segment_2 s1(Ek::Point_2(sa[i].a.x, sa[i].a.y), Ek::Point_2(sa[i].b.x, sa[i].b.y));
    for (int j : near) {
      Ek::Segment_2 s2(Ek::Point_2(sb[j].a.x, sb[j].a.y), Ek::Point_2(sb[j].b.x, sb[j].b.y));
      best = std::min(best, std::sqrt(CGAL::to_double(CGAL::squared_distance(s1, s2))));
    }
  }
  return best;
}

}  // namespace weft::fab
