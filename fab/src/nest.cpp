// True-shape nesting of ribbon pieces onto sheets (the approach of Packaide: no-fit polygons
// from exact Minkowski sums, candidate positions on their boundaries).
//
// Each piece is nested by its nesting shape (outline grown by >= spacing/2, simplified), so two
// shapes with disjoint interiors keep the outlines at least `spacing` apart. For a piece B at an
// orientation, the feasible translations on a sheet are the inner-fit rectangle (B's outline
// inside the sheet minus the margin) minus the union of the no-fit polygons NFP(A_i, B) of the
// pieces already there. Candidates are the vertices of that region: rectangle corners, NFP
// vertices, NFP/rectangle and NFP/NFP edge intersections; each is tested against the NFPs
// (double arithmetic, with a 1e-7 mm tolerance that the 1e-3 mm growth of the shapes absorbs)
// and scored by the area of the sheet's occupied bounding box, then by distance to the
// lower-left corner. The winner is verified exactly (CGAL, true outlines, distance >= spacing,
// inside the margin) before it is committed; a rejected candidate passes to the next best.
// Pieces go in decreasing area, first fit over the open sheets. Past the time budget, the
// remaining pieces are shelf packed by bounding boxes (always valid, less dense).
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "fab_internal.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab::detail {

namespace {

struct Orient {
  double angle = 0;
  Polygon shape;       // nesting shape rotated (piece origin at 0)
  Polygon outline;     // outline rotated
  Box shapeBox, outlineBox;
};

struct Placed {
  int piece, orient;
  Vec2 t;
  Box outlineBox;  // on the sheet
};

struct Sheet {
  std::vector<Placed> placed;
  double shapeArea = 0;
};

struct Candidate {
  Vec2 t;
  double score;
};

bool boxesOverlap(const Box& a, const Box& b, double pad = 0) {
  return !(a.xmin > b.xmax + pad || b.xmin > a.xmax + pad || a.ymin > b.ymax + pad || b.ymin > a.ymax + pad);
}

Box shifted(const Box& b, const Vec2& t) { return Box{b.xmin + t.x, b.ymin + t.y, b.xmax + t.x, b.ymax + t.y}; }

double boundaryDistanceTo(const Vec2& p, const Polygon& poly) {
  double d = INFINITY;
  for (size_t i = 0, n = poly.size(); i < n; ++i) d = std::min(d, pointSegmentDistance(p, poly[i], poly[(i + 1) % n]));
  return d;
}

struct PlacedNfp {
  const PolygonWithHoles* nfp;
  Vec2 t;
  Box box;
};

// Strictly inside the NFP (farther than tol from its boundary): an overlapping position.
bool blocked(const Vec2& p, const PlacedNfp& n, double tol) {
  Vec2 q = p - n.t;
  if (!pointInPolygon(q, n.nfp->outer)) return false;
  for (const Polygon& h : n.nfp->holes)
    if (pointInPolygon(q, h)) return boundaryDistanceTo(q, h) > tol;
  return boundaryDistanceTo(q, n.nfp->outer) > tol;
}

bool segIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d, Vec2& x) {
  Vec2 r = b - a, s = d - c;
  double den = cross(r, s);
  if (std::fabs(den) < 1e-14) return false;
  double t = cross(c - a, s) / den, u = cross(c - a, r) / den;
  if (t < -1e-12 || t > 1 + 1e-12 || u < -1e-12 || u > 1 + 1e-12) return false;
  x = a + r * t;
  return true;
}

class Nester {
 public:
  Nester(const FabOptions& o, FabResult& res, std::chrono::steady_clock::time_point start)
      : m_o(o), m_res(res), m_start(start) {}

  void run() {
    auto& pieces = m_res.pieces;
    m_orients.resize(pieces.size());
    std::vector<double> area(pieces.size());
    for (size_t i = 0; i < pieces.size(); ++i) {
      buildOrients((int)i);
      area[i] = std::fabs(signedArea(pieces[i].nestShape));
    }
    std::vector<int> order(pieces.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = (int)i;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return area[a] > area[b]; });
    const double sheetArea = m_o.bedWidth * m_o.bedHeight;
    for (size_t k = 0; k < order.size(); ++k) {
      int pi = order[k];
      if (m_o.progress && !m_o.progress(0.3 + 0.6 * k / std::max<size_t>(1, order.size()), "nesting")) {
        m_res.status = "cancelled";
        return;
      }
      if (elapsed() > m_o.budgetSeconds) {
        m_res.budgetExceeded = true;
        shelfPack(std::vector<int>(order.begin() + k, order.end()));
        break;
      }
      bool done = false;
      for (size_t s = 0; s < m_sheets.size() && !done; ++s) {
        if (sheetArea - m_sheets[s].shapeArea < 0.9 * area[pi]) continue;
        done = placeOn((int)s, pi);
      }
      if (!done) {
        m_sheets.emplace_back();
        done = placeOn((int)m_sheets.size() - 1, pi);
      }
      if (!done) {
        // Cannot happen for a piece that passed the split check; keep the layout valid anyway.
        m_res.warnings.push_back("piece " + pieces[pi].label + " " + std::to_string(pieces[pi].part) +
                                 " could not be nested; shelf packed");
        m_sheets.pop_back();
        shelfPack({pi});
      }
    }
    finish();
  }

 private:
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
  }

  void buildOrients(int pi) {
    const Piece& p = m_res.pieces[pi];
    std::vector<double> angles;
    const int R = std::max(1, m_o.rotations);
    for (int k = 0; k < R; ++k) angles.push_back(p.fitAngle + 2 * M_PI * k / R);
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
      for (size_t i = 0; i < std::min<size_t>(2, scored.size()); ++i) {
        angles.push_back(scored[i].second);
        angles.push_back(scored[i].second + M_PI);
      }
    }
    for (double a : angles) {
      Orient o;
      o.angle = a;
      o.shape = rotated(p.nestShape, a);
      o.outline = rotated(p.outline, a);
      o.shapeBox = boundingBox(o.shape);
      o.outlineBox = boundingBox(o.outline);
      m_orients[pi].push_back(std::move(o));
    }
  }

  const PolygonWithHoles& nfp(int a, int oa, int b, int ob) {
    auto key = std::make_tuple(a, oa, b, ob);
    auto it = m_cache.find(key);
    if (it != m_cache.end()) return it->second;
    PolygonWithHoles n = noFitPolygon(m_orients[a][oa].shape, m_orients[b][ob].shape);
    return m_cache.emplace(key, std::move(n)).first->second;
  }

  // Best few feasible translations of piece pi at orientation oi on sheet s, best first.
  std::vector<Candidate> candidates(int s, int pi, int oi) {
    const Orient& O = m_orients[pi][oi];
    const double eps = 1e-7, m = m_o.margin;
    Box ifp{m - O.outlineBox.xmin + eps, m - O.outlineBox.ymin + eps, m_o.bedWidth - m - O.outlineBox.xmax - eps,
            m_o.bedHeight - m - O.outlineBox.ymax - eps};
    if (ifp.xmin > ifp.xmax || ifp.ymin > ifp.ymax) return {};
    const Sheet& sh = m_sheets[s];
    std::vector<PlacedNfp> nfps;
    Box occupied;
    for (const Placed& pl : sh.placed) {
      occupied.add(pl.outlineBox);
      const PolygonWithHoles& n = nfp(pl.piece, pl.orient, pi, oi);
      Box b = shifted(boundingBox(n.outer), pl.t);
      if (!boxesOverlap(b, ifp)) continue;
      nfps.push_back({&n, pl.t, b});
    }
    std::vector<Vec2> pts{{ifp.xmin, ifp.ymin}, {ifp.xmax, ifp.ymin}, {ifp.xmin, ifp.ymax}, {ifp.xmax, ifp.ymax}};
    struct Edge {
      Vec2 a, b;
      int owner;
    };
    std::vector<Edge> edges;
    auto inIfp = [&](const Vec2& p) {
      return p.x >= ifp.xmin && p.x <= ifp.xmax && p.y >= ifp.ymin && p.y <= ifp.ymax;
    };
    for (size_t k = 0; k < nfps.size(); ++k) {
      auto addLoop = [&](const Polygon& loop) {
        for (size_t i = 0, n = loop.size(); i < n; ++i) {
          Vec2 a = loop[i] + nfps[k].t, b = loop[(i + 1) % n] + nfps[k].t;
          if (inIfp(a)) pts.push_back(a);
          edges.push_back({a, b, (int)k});
          // Crossings with the inner-fit rectangle's sides.
          const double xs[2] = {ifp.xmin, ifp.xmax}, ys[2] = {ifp.ymin, ifp.ymax};
          for (double x : xs)
            if ((a.x - x) * (b.x - x) < 0) {
              double y = a.y + (x - a.x) * (b.y - a.y) / (b.x - a.x);
              if (y >= ifp.ymin && y <= ifp.ymax) pts.push_back({x, y});
            }
          for (double y : ys)
            if ((a.y - y) * (b.y - y) < 0) {
              double x = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
              if (x >= ifp.xmin && x <= ifp.xmax) pts.push_back({x, y});
            }
        }
      };
      addLoop(nfps[k].nfp->outer);
      for (const Polygon& h : nfps[k].nfp->holes) addLoop(h);
    }
    // Intersections between edges of different NFPs (grid over the inner-fit rectangle).
    if (nfps.size() > 1) {
      const int G = 64;
      double cw = std::max(1e-6, (ifp.xmax - ifp.xmin) / G), chh = std::max(1e-6, (ifp.ymax - ifp.ymin) / G);
      std::vector<std::vector<int>> grid((size_t)G * G);
      for (size_t e = 0; e < edges.size(); ++e) {
        Box b;
        b.add(edges[e].a);
        b.add(edges[e].b);
        if (!boxesOverlap(b, ifp)) continue;
        int x0 = std::clamp((int)((b.xmin - ifp.xmin) / cw), 0, G - 1), x1 = std::clamp((int)((b.xmax - ifp.xmin) / cw), 0, G - 1);
        int y0 = std::clamp((int)((b.ymin - ifp.ymin) / chh), 0, G - 1), y1 = std::clamp((int)((b.ymax - ifp.ymin) / chh), 0, G - 1);
        if ((size_t)(x1 - x0 + 1) * (y1 - y0 + 1) > 4096) continue;  // huge edge: endpoints suffice
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) grid[(size_t)y * G + x].push_back((int)e);
      }
      for (const auto& cell : grid)
        for (size_t i = 0; i < cell.size(); ++i)
          for (size_t j = i + 1; j < cell.size(); ++j) {
            const Edge &e1 = edges[cell[i]], &e2 = edges[cell[j]];
            if (e1.owner == e2.owner) continue;
            Vec2 x;
            if (segIntersect(e1.a, e1.b, e2.a, e2.b, x) && inIfp(x)) pts.push_back(x);
          }
    }
    std::vector<Candidate> out;
    const double W = m_o.bedWidth, H = m_o.bedHeight;
    for (const Vec2& p : pts) {
      bool ok = true;
      for (const PlacedNfp& n : nfps) {
        if (p.x < n.box.xmin || p.x > n.box.xmax || p.y < n.box.ymin || p.y > n.box.ymax) continue;
        if (blocked(p, n, 1e-7)) {
          ok = false;
          break;
        }
      }
      if (!ok) continue;
      Box u = occupied;
      u.add(shifted(O.outlineBox, p));
      Box nb = shifted(O.outlineBox, p);
      double score = u.width() * u.height() + 1e-3 * W * H * ((nb.xmin + nb.xmax) / W + (nb.ymin + nb.ymax) / H);
      out.push_back({p, score});
    }
    std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
    if (out.size() > 6) out.resize(6);
    return out;
  }

  bool verify(int s, int pi, int oi, const Vec2& t, Polygon& placedOutline) {
    const Orient& O = m_orients[pi][oi];
    placedOutline = transformed(m_res.pieces[pi].outline, Rigid2{O.angle, t});
    const double m = m_o.margin;
    for (const Vec2& v : placedOutline)
      if (!(v.x >= m && v.x <= m_o.bedWidth - m && v.y >= m && v.y <= m_o.bedHeight - m)) return false;
    Box b = boundingBox(placedOutline);
    for (const Placed& pl : m_sheets[s].placed) {
      if (!boxesOverlap(b, pl.outlineBox, m_o.spacing + 1)) continue;
      if (!separatedAtLeast(m_res.pieces[pl.piece].placedOutline, placedOutline, m_o.spacing)) return false;
    }
    return true;
  }

  bool placeOn(int s, int pi) {
    struct Best {
      int oi = -1;
      Candidate c{};
    };
    std::vector<std::pair<Candidate, int>> all;
    for (size_t oi = 0; oi < m_orients[pi].size(); ++oi)
      for (const Candidate& c : candidates(s, pi, (int)oi)) all.push_back({c, (int)oi});
    std::sort(all.begin(), all.end(), [](auto& a, auto& b) { return a.first.score < b.first.score; });
    for (size_t k = 0; k < std::min<size_t>(all.size(), 8); ++k) {
      Polygon placed;
      if (!verify(s, pi, all[k].second, all[k].first.t, placed)) continue;
      Piece& p = m_res.pieces[pi];
      p.sheet = s;
      p.place = Rigid2{m_orients[pi][all[k].second].angle, all[k].first.t};
      p.placedOutline = std::move(placed);
      m_sheets[s].placed.push_back({pi, all[k].second, all[k].first.t, boundingBox(p.placedOutline)});
      m_sheets[s].shapeArea += std::fabs(signedArea(p.nestShape));
      return true;
    }
    return false;
  }

  // Bounding-box shelves on fresh sheets (fallback past the budget).
  void shelfPack(const std::vector<int>& rest) {
    const double m = m_o.margin, gap = m_o.spacing + 0.01;
    double x = m, y = m, rowH = 0;
    int s = -1;
    for (int pi : rest) {
      Piece& p = m_res.pieces[pi];
      int oi = 0;  // the fit angle
      const Orient& O = m_orients[pi][oi];
      double w = O.outlineBox.width(), h = O.outlineBox.height();
      if (s >= 0 && x + w > m_o.bedWidth - m) {
        x = m;
        y += rowH + gap;
        rowH = 0;
      }
      if (s < 0 || y + h > m_o.bedHeight - m) {
        m_sheets.emplace_back();
        s = (int)m_sheets.size() - 1;
        x = m;
        y = m;
        rowH = 0;
      }
      Vec2 t{x - O.outlineBox.xmin + 1e-6, y - O.outlineBox.ymin + 1e-6};
      p.sheet = s;
      p.place = Rigid2{O.angle, t};
      p.placedOutline = transformed(p.outline, p.place);
      m_sheets[s].placed.push_back({pi, oi, t, boundingBox(p.placedOutline)});
      x += w + gap;
      rowH = std::max(rowH, h);
    }
  }

  void finish() {
    m_res.sheets.clear();
    const double sheetArea = m_o.bedWidth * m_o.bedHeight;
    double used = 0, usedBoxes = 0;
    for (size_t s = 0; s < m_sheets.size(); ++s) {
      SheetInfo si;
      si.index = (int)s;
      Box occ;
      for (const Placed& pl : m_sheets[s].placed) {
        si.pieces.push_back(pl.piece);
        si.usedArea += m_res.pieces[pl.piece].area;
        occ.add(pl.outlineBox);
      }
      si.utilisation = si.usedArea / sheetArea;
      used += si.usedArea;
      if (!occ.empty()) usedBoxes += occ.width() * occ.height();
      m_res.sheets.push_back(si);
    }
    m_res.totalOutlineArea = used;
    m_res.utilisation = m_sheets.empty() ? 0 : used / (sheetArea * m_sheets.size());
    m_res.utilisationUsed = usedBoxes > 0 ? used / usedBoxes : 0;
  }

  const FabOptions& m_o;
  FabResult& m_res;
  std::chrono::steady_clock::time_point m_start;
  std::vector<std::vector<Orient>> m_orients;
  std::vector<Sheet> m_sheets;
  std::map<std::tuple<int, int, int, int>, PolygonWithHoles> m_cache;
};

}  // namespace

void nestPieces(const FabOptions& o, FabResult& result, std::chrono::steady_clock::time_point start) {
  Nester n(o, result, start);
  n.run();
}

void verifyLayout(FabResult& r) {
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
