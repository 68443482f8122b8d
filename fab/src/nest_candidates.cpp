// Candidate translations of a piece on a sheet (see the top of nest.cpp): the vertices of the
// inner-fit rectangle minus the union of the placed pieces' no-fit polygons, their scores, and the
// exact verification of a chosen one. Millimetres.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "nest_internal.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab::detail::nesting {

// The container of the current trial on a sheet: the usable bed, narrowed for strip trials.
Box Nester::container() const {
  const double m = m_o.margin;
  const double w = (m_o.bedWidth - 2 * m) * m_trial.widthFraction;
  return Box{m, m, m + w, m_o.bedHeight - m};
}

// The NFPs of the placed pieces that can meet the inner-fit rectangle ifp, mapped (rotation step,
// sign, translation) straight into one edge list in sheet coordinates (sc.edges, one owner per
// NFP) without copying the cached polygons; their vertices and crossings with ifp's sides go to
// sc.pts. Returns the number of owners; `occupied` becomes the box of the placed outlines.
int Nester::gatherNfpEdges(const Sheet& sh, int pi, int oi, const Box& ifp, Scratch& sc, Box& occupied) {
  const Orient& O = m_orients[pi][oi];
  std::vector<Edge>& edges = sc.edges;
  std::vector<Vec2>& pts = sc.pts;
  int owners = 0;
  auto inIfp = [&](const Vec2& p) {
    return p.x >= ifp.xmin && p.x <= ifp.xmax && p.y >= ifp.ymin && p.y <= ifp.ymax;
  };
  for (const Placed& pl : sh.placed) {
    occupied.add(pl.outlineBox);
    // Cheap reject by boxes: the NFP lies within the sum of the shapes' boxes.
    const Box& A = m_orients[pl.piece][pl.orient].shapeBox;
    Box b{A.xmin - O.shapeBox.xmax + pl.t.x, A.ymin - O.shapeBox.ymax + pl.t.y, A.xmax - O.shapeBox.xmin + pl.t.x,
          A.ymax - O.shapeBox.ymin + pl.t.y};
    if (!boxesOverlap(b, ifp)) continue;
    NfpUse u;
    const CachedNfp& cn = cachedNfp(pl.piece, pl.orient, pi, oi, u);
    // The mapped NFP's box (exact for quarter turns, a superset otherwise).
    Box nb;
    for (const Vec2& q : {Vec2(cn.box.xmin, cn.box.ymin), Vec2(cn.box.xmax, cn.box.ymin),
                          Vec2(cn.box.xmin, cn.box.ymax), Vec2(cn.box.xmax, cn.box.ymax)})
      nb.add(rotStep(q, u.rot, m_R) * u.sign + pl.t);
    if (!boxesOverlap(nb, ifp)) continue;
    const int k = owners++;
    const RotMap map(u.rot, m_R, u.sign, pl.t);
    auto addLoop = [&](const Polygon& loop) {
      const size_t n = loop.size();
      if (n == 0) return;
      const size_t e0 = edges.size();
      for (size_t i = 0; i < n; ++i) edges.push_back({map(loop[i]), {}, k});
      for (size_t i = 0; i < n; ++i) edges[e0 + i].b = edges[e0 + (i + 1) % n].a;
      for (size_t i = e0; i < e0 + n; ++i) {
        const Vec2 &a = edges[i].a, &b = edges[i].b;
        if (inIfp(a)) pts.push_back(a);
        // Crossings with the inner-fit rectangle's sides.
        for (double x : {ifp.xmin, ifp.xmax})
          if ((a.x - x) * (b.x - x) < 0) {
            double y = a.y + (x - a.x) * (b.y - a.y) / (b.x - a.x);
            if (y >= ifp.ymin && y <= ifp.ymax) pts.push_back({x, y});
          }
        for (double y : {ifp.ymin, ifp.ymax})
          if ((a.y - y) * (b.y - y) < 0) {
            double x = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
            if (x >= ifp.xmin && x <= ifp.xmax) pts.push_back({x, y});
          }
      }
    };
    addLoop(cn.nfp.outer);
    for (const Polygon& h : cn.nfp.holes) addLoop(h);
  }
  return owners;
}

// Intersections between edges of different NFPs inside ifp (grid over the inner-fit rectangle),
// appended to sc.pts.
void Nester::addNfpCrossings(const Box& ifp, Scratch& sc) {
  const std::vector<Edge>& edges = sc.edges;
  std::vector<Vec2>& pts = sc.pts;
  auto inIfp = [&](const Vec2& p) {
    return p.x >= ifp.xmin && p.x <= ifp.xmax && p.y >= ifp.ymin && p.y <= ifp.ymax;
  };
  const int G = 64;
  double cw = std::max(1e-6, (ifp.xmax - ifp.xmin) / G), chh = std::max(1e-6, (ifp.ymax - ifp.ymin) / G);
  std::vector<std::vector<int>>& grid = sc.grid;
  grid.resize((size_t)G * G);
  for (auto& cell : grid) cell.clear();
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

namespace {
// The band of height y.
template <class Scratch>
int bandRow(const Scratch& sc, double y) {
  return std::clamp((int)std::floor((y - sc.bandY0) / sc.bandHeight), 0, sc.bandRows - 1);
}
}  // namespace

// Bands: the edges by the rows of the inner-fit rectangle their y range (grown by tol) meets
// (sc.bandStart/bandList, CSR), and the per-owner flags of blockedAt().
void Nester::buildBands(const Box& ifp, double tol, Scratch& sc, int owners) {
  const std::vector<Edge>& edges = sc.edges;
  const int rows = std::clamp((int)(edges.size() / 4), 1, 2048);
  sc.bandRows = rows;
  sc.bandY0 = ifp.ymin;
  sc.bandHeight = std::max(1e-9, (ifp.ymax - ifp.ymin) / rows);
  std::vector<int>& start = sc.bandStart;
  std::vector<int>& list = sc.bandList;
  start.assign((size_t)rows + 1, 0);
  auto edgeRows = [&](const Edge& e, int& r0, int& r1) {
    const double lo = std::min(e.a.y, e.b.y) - tol, hi = std::max(e.a.y, e.b.y) + tol;
    if (hi < ifp.ymin || lo > ifp.ymax) return false;
    r0 = bandRow(sc, lo);
    r1 = bandRow(sc, hi);
    return true;
  };
  for (const Edge& e : edges) {
    int r0, r1;
    if (!edgeRows(e, r0, r1)) continue;
    for (int r = r0; r <= r1; ++r) ++start[(size_t)r + 1];
  }
  for (int r = 0; r < rows; ++r) start[(size_t)r + 1] += start[r];
  list.resize((size_t)start[rows]);
  {
    std::vector<int>& fill = sc.bandFill;
    fill.assign(start.begin(), start.end() - 1);
    for (size_t i = 0; i < edges.size(); ++i) {
      int r0, r1;
      if (!edgeRows(edges[i], r0, r1)) continue;
      for (int r = r0; r <= r1; ++r) list[(size_t)fill[r]++] = (int)i;
    }
  }
  sc.parity.assign((size_t)owners, 0);
  sc.near.assign((size_t)owners, 0);
}

// A candidate p is blocked by NFP k when it lies inside k's region (even-odd over all of k's
// loops: the outer boundary minus the pockets) and farther than tol from every edge of k; both
// are decided on the edges of p's band only.
bool Nester::blockedAt(const Vec2& p, double tol, Scratch& sc) {
  const std::vector<Edge>& edges = sc.edges;
  const std::vector<int>& start = sc.bandStart;
  const std::vector<int>& list = sc.bandList;
  std::vector<char>& parity = sc.parity;
  std::vector<char>& near = sc.near;
  std::vector<int>& touched = sc.touched;
  const double tol2 = tol * tol;
  const int r = bandRow(sc, p.y);
  touched.clear();
  for (int j = start[r]; j < start[(size_t)r + 1]; ++j) {
    const Edge& e = edges[(size_t)list[(size_t)j]];
    const Vec2 &a = e.a, &b = e.b;
    bool touch = false;
    if ((a.y > p.y) != (b.y > p.y)) {
      const double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (p.x < x) parity[(size_t)e.owner] ^= 1, touch = true;
    }
    if (p.x >= std::min(a.x, b.x) - tol && p.x <= std::max(a.x, b.x) + tol && !near[(size_t)e.owner]) {
      const Vec2 ab = b - a, ap = p - a;
      const double l2 = dot(ab, ab);
      const double t = l2 > 0 ? std::clamp(dot(ap, ab) / l2, 0.0, 1.0) : 0.0;
      const Vec2 d = ap - ab * t;
      if (dot(d, d) <= tol2) near[(size_t)e.owner] = 1, touch = true;
    }
    if (touch) touched.push_back(e.owner);
  }
  bool blocked = false;
  for (int k : touched) {
    if (parity[(size_t)k] && !near[(size_t)k]) blocked = true;
  }
  for (int k : touched) parity[(size_t)k] = near[(size_t)k] = 0;
  return blocked;
}

// The score of translation p of orientation O in container c, without the skyline waste (a lower
// bound of the Waste score, the score itself for the others).
double Nester::lowerBound(const Orient& O, const Vec2& p, const Box& c, const Box& occupied) const {
  const double W = m_o.bedWidth, H = m_o.bedHeight;
  if (m_trial.score == Score::Waste)
    return m_trial.lift * O.shapeBox.width() * (O.centroid.y + p.y - c.ymin) + 1e-3 * (O.centroid.x + p.x);
  if (m_trial.score == Score::Gravity) {
    // Bottom-left fill by the centroid: lowest first, then leftmost.
    const Vec2 g = O.centroid + p;
    return g.y + 0.05 * g.x;
  }
  const Box nb = shifted(O.outlineBox, p);
  Box u = occupied;
  u.add(nb);
  return u.width() * u.height() + 1e-3 * W * H * ((nb.xmin + nb.xmax) / W + (nb.ymin + nb.ymax) / H);
}

// Best few feasible translations of piece pi at orientation oi on a sheet, best first.
//
// The NFPs of the placed pieces are mapped (rotation step, sign, translation) straight into
// one edge list in sheet coordinates, without copying the cached polygons. A candidate p is
// blocked by NFP k when it lies inside k's region (even-odd over all of k's loops: the outer
// boundary minus the pockets) and farther than the tolerance from every edge of k; both are
// decided with horizontal bands over the inner-fit rectangle (each band lists the edges whose
// y range meets it), so a test costs the edges of one band instead of every vertex of every
// NFP whose box contains p.
std::vector<Candidate> Nester::candidates(const Sheet& sh, int pi, int oi, Scratch& sc) {
  const Orient& O = m_orients[pi][oi];
  const double eps = 1e-7, tol = 1e-7;
  const Box c = container();
  Box ifp{c.xmin - O.outlineBox.xmin + eps, c.ymin - O.outlineBox.ymin + eps, c.xmax - O.outlineBox.xmax - eps,
          c.ymax - O.outlineBox.ymax - eps};
  if (ifp.xmin > ifp.xmax || ifp.ymin > ifp.ymax) return {};
  sc.edges.clear();
  sc.pts.assign({{ifp.xmin, ifp.ymin}, {ifp.xmax, ifp.ymin}, {ifp.xmin, ifp.ymax}, {ifp.xmax, ifp.ymax}});
  Box occupied;
  const int owners = gatherNfpEdges(sh, pi, oi, ifp, sc, occupied);
  if (owners > 1) addNfpCrossings(ifp, sc);
  buildBands(ifp, tol, sc, owners);
  // Scores: the skyline-waste score is its lift and drift terms plus the waste below the
  // piece (>= 0), the others are cheap. Points go in the order of that lower bound; the
  // blocked test (the cost) runs only until the best kMaxCandidates feasible scores are
  // known to beat every remaining bound.
  std::vector<Candidate>& byBound = sc.byBound;
  byBound.clear();
  for (const Vec2& p : sc.pts) byBound.push_back({p, lowerBound(O, p, c, occupied)});
  std::sort(byBound.begin(), byBound.end(), [](const Candidate& a, const Candidate& b) {
    return a.score < b.score || (a.score == b.score && (a.t.x < b.t.x || (a.t.x == b.t.x && a.t.y < b.t.y)));
  });
  std::vector<Candidate> out;
  for (const Candidate& cb : byBound) {
    if (out.size() >= kMaxCandidates && cb.score >= out.back().score) break;
    if (owners > 0 && blockedAt(cb.t, tol, sc)) continue;
    const double score =
        m_trial.score == Score::Waste ? cb.score + wasteBelow(sh, O, cb.t, c) : cb.score;
    auto at = std::upper_bound(out.begin(), out.end(), score,
                               [](double v, const Candidate& x) { return v < x.score; });
    out.insert(at, Candidate{cb.t, score});
    if (out.size() > kMaxCandidates) out.pop_back();
  }
  return out;
}

// Area between the lower envelope of piece orientation O at translation t and the sheet's
// skyline, over the columns the piece spans (columns where the piece passes under the
// skyline, into a pocket, cost nothing).
double Nester::wasteBelow(const Sheet& sh, const Orient& O, const Vec2& t, const Box& c) const {
  const double x0 = O.shapeBox.xmin + t.x;
  const long n = (long)O.bottom.size();
  const long j0 = std::max(0L, (long)std::ceil((x0 - c.xmin) / kSkylineColumn - 0.5));
  const long j1 = (long)std::floor((x0 + O.shapeBox.width() - c.xmin) / kSkylineColumn - 0.5);
  double w = 0;
  for (long j = j0; j <= j1; ++j) {
    const double xc = c.xmin + (j + 0.5) * kSkylineColumn;
    long k = std::lround((xc - x0) / kProfileStep);
    if (k < 0 || k >= n) continue;
    const double sky = sh.sky.empty() || j >= (long)sh.sky.size() ? c.ymin : sh.sky[j];
    const double gap = O.bottom[k] + t.y - sky;
    if (gap > 0) w += gap;
  }
  return w * kSkylineColumn;
}

// Raises the skyline of sheet sh (container c) to the top of the placed piece.
void Nester::raiseSkyline(Sheet& sh, const Orient& O, const Vec2& t, const Box& c) const {
  if (sh.sky.empty()) sh.sky.assign(skyColumns(c), c.ymin);
  const double x0 = O.shapeBox.xmin + t.x;
  for (size_t k = 0; k < O.top.size(); ++k) {
    const double x = x0 + k * kProfileStep;
    const long j = (long)std::floor((x - c.xmin) / kSkylineColumn);
    if (j < 0 || j >= (long)sh.sky.size()) continue;
    sh.sky[j] = std::max(sh.sky[j], (double)O.top[k] + t.y);
  }
}

bool Nester::verify(const Sheet& sh, int pi, int oi, const Vec2& t, Polygon& placedOutline) {
  const Orient& O = m_orients[pi][oi];
  placedOutline = transformed(m_res.pieces[pi].outline, Rigid2{O.angle, t});
  const double m = m_o.margin;
  for (const Vec2& v : placedOutline)
    if (!(v.x >= m && v.x <= m_o.bedWidth - m && v.y >= m && v.y <= m_o.bedHeight - m)) return false;
  Box b = boundingBox(placedOutline);
  for (const Placed& pl : sh.placed) {
    if (pl.piece == pi) continue;
    if (!boxesOverlap(b, pl.outlineBox, m_o.spacing + 1)) continue;
    if (!separatedAtLeast(m_placedOutline[pl.piece]->outline, placedOutline, m_o.spacing)) return false;
  }
  return true;
}

// Verified candidates of piece pi on sheet s of L, best first (at most `want`).
std::vector<std::pair<Candidate, int>> Nester::ranked(const Sheet& sh, int pi) {
  // The NFPs this piece needs against everything on the sheet, computed in parallel.
  std::vector<NfpKey> keys;
  for (const Placed& pl : sh.placed)
    for (size_t oi = 0; oi < m_orients[pi].size(); ++oi)
      keys.push_back(nfpUse(pl.piece, pl.orient, pi, (int)oi).key);
  ensureNfps(std::move(keys));
  // The orientations are independent (the NFP cache is only read here): one task each.
  const size_t no = m_orients[pi].size();
  if (m_scratch.size() < no) m_scratch.resize(no);
  std::vector<std::vector<Candidate>> per(no);
  auto one = [&](size_t oi) { per[oi] = candidates(sh, pi, (int)oi, m_scratch[oi]); };
  if (no > 1 && m_arena) {
    m_arena->execute([&] { tbb::parallel_for(size_t(0), no, one); });
  } else {
    for (size_t oi = 0; oi < no; ++oi) one(oi);
  }
  std::vector<std::pair<Candidate, int>> all;
  for (size_t oi = 0; oi < no; ++oi)
    for (const Candidate& c : per[oi]) all.push_back({c, (int)oi});
  std::sort(all.begin(), all.end(), [](auto& a, auto& b) { return a.first.score < b.first.score; });
  return all;
}

}  // namespace weft::fab::detail::nesting
