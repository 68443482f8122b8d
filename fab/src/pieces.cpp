// Planar ribbons and their splitting into cut pieces.
//
// A ribbon's rest shape (Design: per-edge rest lengths, turning angles, widths) is integrated into
// a planar centerline in mm (reference-notes §9.2). A piece is an arclength interval [s0, s1] of
// that centerline; every piece but the last of an open ribbon carries an overlap tab of length
// `tab` past the point where the next piece starts (closed ribbons reconnect with such a tab too).
// A piece is acceptable when its outline is simple, its spacing-inflated nesting shape is simple
// and it fits the bed minus the margins at some rotation. Splits are placed where the tab and a
// clearance around it avoid every crossing; the greedy farthest acceptable split gives the fewest
// pieces for a given start (acceptability shrinks monotonically with the interval).
#include <algorithm>
#include <cmath>
#include <functional>

#include "fab_internal.hpp"
#include "weft/errors.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab {

PlanarRibbon planarRibbon(const DesignRibbon& ribbon, double mmPerUnit, int repeatClosed) {
  const size_t n = ribbon.restLengths.size();
  if (n == 0) throw InputError("ribbon " + ribbon.label + ": no edges");
  if (ribbon.turningAngles.size() != n || ribbon.widths.size() != n)
    throw InputError("ribbon " + ribbon.label + ": restLengths, turningAngles and widths differ in size");
  for (size_t k = 0; k < n; ++k) {
    if (!(ribbon.restLengths[k] > 0) || !std::isfinite(ribbon.restLengths[k]))
      throw InputError("ribbon " + ribbon.label + ": rest length " + std::to_string(k) + " is not positive");
    if (!(ribbon.widths[k] > 0) || !std::isfinite(ribbon.widths[k]))
      throw InputError("ribbon " + ribbon.label + ": width " + std::to_string(k) + " is not positive");
    if (!std::isfinite(ribbon.turningAngles[k]))
      throw InputError("ribbon " + ribbon.label + ": turning angle " + std::to_string(k) + " is not finite");
  }
  PlanarRibbon r;
  r.closed = ribbon.closed;
  const int reps = ribbon.closed ? std::max(1, repeatClosed) : 1;
  std::vector<double> len, turn;
  for (int rep = 0; rep < reps; ++rep)
    for (size_t k = 0; k < n; ++k) {
      len.push_back(ribbon.restLengths[k] * mmPerUnit);
      // An open ribbon's first turn only rotates the whole strip; keep it for consistency.
      turn.push_back(ribbon.turningAngles[k]);
      r.halfWidths.push_back(0.5 * ribbon.widths[k] * mmPerUnit);
    }
  r.points = integrateCenterline(len, turn);
  r.cum = cumulativeLengths(r.points);
  r.length = 0;
  for (size_t k = 0; k < n; ++k) r.length += ribbon.restLengths[k] * mmPerUnit;
  return r;
}

void extractInterval(const PlanarRibbon& r, double s0, double s1, Polyline& points, std::vector<double>& hw) {
  points.clear();
  hw.clear();
  const double total = r.cum.back();
  s0 = std::clamp(s0, 0.0, total);
  s1 = std::clamp(s1, s0, total);
  size_t k0 = std::upper_bound(r.cum.begin(), r.cum.end(), s0) - r.cum.begin();  // first vertex > s0
  k0 = std::clamp<size_t>(k0, 1, r.points.size() - 1);
  points.push_back(pointAtArclength(r.points, r.cum, s0));
  size_t k = k0;
  for (; k < r.points.size() && r.cum[k] < s1; ++k) {
    if (r.cum[k] - s0 > 1e-9) {
      points.push_back(r.points[k]);
      hw.push_back(r.halfWidths[k - 1]);
    }
  }
  size_t e = std::min(std::max<size_t>(k, 1), r.points.size() - 1);
  points.push_back(pointAtArclength(r.points, r.cum, s1));
  hw.push_back(r.halfWidths[e - 1]);
  if ((points.back() - points[points.size() - 2]).norm() < 1e-9 && points.size() > 2) {
    points.pop_back();
    hw.pop_back();
  }
}

namespace detail {

namespace {

// Best rotation at which the hull fits the usable bed; returns false if none.
//
// The smallest-area box of a convex polygon has a side on one of its edges (rotating calipers),
// so when the best hull-edge box meets every limit it is the answer and the 1-degree scan is
// skipped; when even the hull's smallest breadth or box area exceeds a limit nothing fits. Only
// the pieces in between (long ones near the bed's size, the binary search of the splitting)
// pay for the scan.
bool fitAngle(const Polygon& hull, double w, double h, double maxArea, double maxBreadth, double& angle) {
  {
    double bestArea = INFINITY, minBreadth = INFINITY, bestAngle = 0;
    bool bestFits = false;
    for (size_t i = 0; i < hull.size(); ++i) {
      Vec2 e = hull[(i + 1) % hull.size()] - hull[i];
      const double a = -std::atan2(e.y, e.x);
      const Box b = rotatedBox(hull, a);
      const double bw = b.width(), bh = b.height(), area = bw * bh;
      minBreadth = std::min(minBreadth, std::min(bw, bh));
      if (area < bestArea) {
        bestArea = area;
        // The edge-aligned box either way round.
        const bool asIs = bw <= w && bh <= h, turned = bh <= w && bw <= h;
        bestFits = (asIs || turned) && area <= maxArea && std::min(bw, bh) <= maxBreadth;
        bestAngle = asIs ? a : a + M_PI / 2;
      }
    }
    if (hull.size() >= 3) {
      if (minBreadth > std::min(std::min(w, h), maxBreadth) || bestArea > maxArea) return false;
      if (bestFits) {
        angle = bestAngle;
        return true;
      }
    }
  }
  std::vector<double> cands;
  for (int i = 0; i < 180; ++i) cands.push_back(i * M_PI / 180);
  for (size_t i = 0; i < hull.size(); ++i) {
    Vec2 e = hull[(i + 1) % hull.size()] - hull[i];
    double a = -std::atan2(e.y, e.x);
    cands.push_back(a);
    cands.push_back(a + M_PI / 2);
  }
  double best = INFINITY;
  bool found = false;
  for (double a : cands) {
    Box b = rotatedBox(hull, a);
    if (b.width() <= w && b.height() <= h && b.width() * b.height() <= maxArea &&
        std::min(b.width(), b.height()) <= maxBreadth) {
      double score = b.width() * b.height();
      if (score < best) best = score, angle = a, found = true;
    }
  }
  return found;
}

}  // namespace

void buildPieceGeometry(const PlanarRibbon& r, double s0, double s1, const FabOptions& o, Piece& piece,
                        PieceCheck& check, bool finalPiece) {
  check = PieceCheck{};
  piece.s0 = s0;
  piece.s1 = s1;
  extractInterval(r, s0, s1, piece.centerline, piece.halfWidths);
  piece.length = polylineLength(piece.centerline);
  piece.designOutline = offsetStrip(piece.centerline, piece.halfWidths);
  if (signedArea(piece.designOutline) < 0) std::reverse(piece.designOutline.begin(), piece.designOutline.end());
  piece.area = std::fabs(signedArea(piece.designOutline));
  piece.outline = piece.designOutline;
  piece.cutArea = piece.area;
  // The kerf-compensated cut line lies within `kerfReach` of the design outline.
  const double kerfReach = o.kerf > 0 ? 0.5 * o.kerf / std::cos(M_PI / kKerfSides) + 1e-6 : 0.0;
  const double safety = 1e-6;
  Polygon hull = convexHull(piece.designOutline);
  const double uw = o.bedWidth - 2 * o.margin - safety - 2 * kerfReach;
  const double uh = o.bedHeight - 2 * o.margin - safety - 2 * kerfReach;
  const double frac = o.pieceAreaFraction > 0 ? std::min(1.0, o.pieceAreaFraction) : 1.0;
  const double breadth = o.pieceBreadth > 0 ? o.pieceBreadth : INFINITY;
  check.fits = fitAngle(hull, uw, uh, frac * uw * uh, breadth, piece.fitAngle);
  if (!check.fits) return;
  check.outlineSimple = isSimplePolygon(piece.designOutline);
  if (!check.outlineSimple) return;
  if (o.kerf > 0 && finalPiece) {
    bool holes = false;
    piece.outline = grownOutline(piece.designOutline, 0.5 * o.kerf, kKerfSides, &holes);
    piece.cutArea = std::fabs(signedArea(piece.outline));
    check.outlineSimple = !holes && isSimplePolygon(piece.outline);
    if (!check.outlineSimple) return;
  }
  // Nesting shape: a tube around the simplified centerline that contains the outline grown by
  // spacing/2. Every outline edge is assigned to its nearest simplified segment (both end points
  // within `reach` of it); each segment's tube radius is the largest reach of its edges, so a
  // strip of varying width (the paper's density-based widths) is nested at its own width along
  // its length, not at its widest. Simplified segments are subdivided where the half-width
  // varies by more than the simplification tolerance along them.
  std::vector<int> keep = simplifyIndices(piece.centerline, o.simplifyTolerance);
  {
    std::vector<int> fine{keep.front()};
    std::function<void(int, int)> refine = [&](int i0, int i1) {
      double lo = INFINITY, hi = -INFINITY;
      for (int k = i0; k < i1; ++k) lo = std::min(lo, piece.halfWidths[k]), hi = std::max(hi, piece.halfWidths[k]);
      if (i1 - i0 >= 2 && hi - lo > o.simplifyTolerance) {
        const int mid = (i0 + i1) / 2;
        refine(i0, mid);
        refine(mid, i1);
        return;
      }
      fine.push_back(i1);
    };
    for (size_t j = 0; j + 1 < keep.size(); ++j) refine(keep[j], keep[j + 1]);
    keep = std::move(fine);
  }
  Polyline simple;
  for (int i : keep) simple.push_back(piece.centerline[i]);
  const size_t segs = simple.size() - 1;
  std::vector<double> segReach(segs, 0.0);
  const Polygon& shape = piece.designOutline;
  const size_t n = shape.size();
  for (size_t i = 0; i < n; ++i) {
    const Vec2 &q1 = shape[i], &q2 = shape[(i + 1) % n];
    double bestEdge = INFINITY;
    size_t bestSeg = 0;
    for (size_t j = 0; j < segs; ++j) {
      double d = std::max(pointSegmentDistance(q1, simple[j], simple[j + 1]),
                          pointSegmentDistance(q2, simple[j], simple[j + 1]));
      if (d < bestEdge) bestEdge = d, bestSeg = j;
    }
    segReach[bestSeg] = std::max(segReach[bestSeg], bestEdge);
  }
  // A segment that no outline edge chose still needs its own strip's half-width.
  for (size_t j = 0; j < segs; ++j) {
    double hw = 0;
    for (int k = keep[j]; k < keep[j + 1]; ++k) hw = std::max(hw, piece.halfWidths[k]);
    segReach[j] = std::max(segReach[j], hw);
  }
  // Each segment also takes its neighbours' reach: the round end of a neighbour's capsule
  // reaches past the shared vertex into this segment's part of the tube (the offset joins
  // there are miters or steps, not round).
  std::vector<double> grow(segs);
  for (size_t j = 0; j < segs; ++j) {
    double r = segReach[j];
    if (j > 0) r = std::max(r, segReach[j - 1]);
    if (j + 1 < segs) r = std::max(r, segReach[j + 1]);
    grow[j] = r + kerfReach + 0.5 * o.spacing + 1e-3;
  }
  OffsetOptions opt;
  // Square end caps just past the outline's flat ends grown by spacing/2 (not the whole tube
  // radius past the end: pieces laid end to end in a row then sit `spacing` apart, not 2 tube
  // radii). An outline vertex beyond an end line whose nearest tube point is the end point lies
  // within the end segment's reach of it, so the cap [0, e] x [-grow, grow] holds the outline
  // grown by spacing/2 there (vertices farther away, e.g. across a curled strip, are in the
  // tube body).
  auto capPast = [&](const Vec2& end, const Vec2& outward, double reach) {
    double e = 0;
    for (const Vec2& q : shape)
      if ((q - end).norm() <= reach + 1e-6) e = std::max(e, dot(q - end, outward));
    return e + kerfReach + 0.5 * o.spacing + 1e-3;
  };
  opt.capStart = capPast(simple.front(), normalized(simple[0] - simple[1]), segReach.front());
  opt.capEnd = capPast(simple.back(), normalized(simple.back() - simple[simple.size() - 2]), segReach.back());
  piece.nestShape = offsetStrip(simple, grow, opt);
  if (signedArea(piece.nestShape) < 0) std::reverse(piece.nestShape.begin(), piece.nestShape.end());
  check.nestSimple = isSimplePolygon(piece.nestShape);
}

void splitRibbon(const Design& d, int ribbonIndex, const RibbonPlan& plan, const FabOptions& o, FabResult& result,
                 int& joinCounter, std::vector<JoinAtPiece>& joins) {
  const DesignRibbon& rib = d.ribbons[ribbonIndex];
  const PlanarRibbon& pr = plan.planar;
  const double L = pr.length, T = plan.tab;
  const bool closed = pr.closed;
  const double clr = crossingClearance(plan.width);
  const double step = std::max(1.0, std::min(5.0, L / 400));

  // Crossing positions (repeated around a closed ribbon).
  std::vector<double> cs;
  for (double s : plan.crossingS) {
    cs.push_back(s);
    if (closed) {
      cs.push_back(s + L);
      cs.push_back(s + 2 * L);
      cs.push_back(s - L);
    }
  }
  std::sort(cs.begin(), cs.end());
  // Where a split at b may go. Level 0: the tab [b, b+T] and a clearance around it avoid every
  // crossing; level 1: only the two cut edges (b and b+T) keep the clearance (the tab may
  // cover a crossing); level 2: anywhere.
  auto freeOf = [&](double lo, double hi) {
    auto it = std::lower_bound(cs.begin(), cs.end(), lo);
    return it == cs.end() || *it >= hi;
  };
  auto allowed = [&](double b, int level) {
    if (level == 0) return freeOf(b - clr, b + T + clr);
    if (level == 1) return freeOf(b - clr, b + clr) && freeOf(b + T - clr, b + T + clr);
    return true;
  };

  struct Interval {
    double s0, s1;
    std::string reason;  // why it ends here (for the split after it)
  };
  auto check = [&](double s0, double s1, Piece* out = nullptr) {
    Piece p;
    PieceCheck c;
    buildPieceGeometry(pr, s0, s1, o, p, c, /*finalPiece=*/false);
    if (out) *out = std::move(p);
    return c;
  };

  // Greedy farthest splitting of [a, end] (+ endTab), with cut candidates `cand` (sorted).
  auto greedy = [&](double a, double end, double endTab, const std::vector<double>& cand,
                    std::vector<Interval>& out) -> bool {
    out.clear();
    for (int guard = 0; guard < 10000; ++guard) {
      PieceCheck whole = check(a, end + endTab);
      if (whole.ok()) {
        out.push_back({a, end + endTab, ""});
        return true;
      }
      auto lo = std::lower_bound(cand.begin(), cand.end(), a + T + 1.0);
      auto hi = std::lower_bound(cand.begin(), cand.end(), end - 1.0);
      if (lo >= hi) return false;
      if (!check(a, *lo + T).ok()) return false;
      size_t L0 = lo - cand.begin(), H0 = (hi - cand.begin()) - 1;  // ok(L0) known
      while (L0 < H0) {
        size_t mid = (L0 + H0 + 1) / 2;
        if (check(a, cand[mid] + T).ok())
          L0 = mid;
        else
          H0 = mid - 1;
      }
      double b = cand[L0];
      PieceCheck next = (L0 + 1 < cand.size() && cand[L0 + 1] < end - 1.0) ? check(a, cand[L0 + 1] + T) : whole;
      out.push_back({a, b + T, next.ok() ? whole.reason() : next.reason()});
      a = b;
    }
    return false;
  };

  auto makeCandidates = [&](double from, double to, int level) {
    std::vector<double> cand;
    for (double b = from + step; b < to; b += step)
      if (allowed(b, level)) cand.push_back(b);
    // Also positions centred on the crossing gaps (the step may miss narrow windows).
    for (size_t i = 0; i + 1 < cs.size(); ++i) {
      double mid = 0.5 * (cs[i] + cs[i + 1]);
      for (double m : {mid - 0.5 * T, mid, mid - T})
        if (m > from && m < to && allowed(m, level)) cand.push_back(m);
    }
    std::sort(cand.begin(), cand.end());
    return cand;
  };

  std::vector<Interval> best;
  double bestStart = 0;
  int level = 0;
  for (; level <= 2 && best.empty(); ++level) {
    if (!closed) {
      std::vector<double> cand = makeCandidates(0, L - T - 1.0, level);
      if (!greedy(0, L, 0, cand, best)) best.clear();
      continue;
    }
    // Try a few places to open the loop; keep the one with the fewest (then most even) pieces.
    std::vector<double> all = makeCandidates(-step * 0.5, L - step * 0.5, level);
    std::vector<double> starts;
    const size_t tries = std::min<size_t>(all.size(), 8);
    for (size_t i = 0; i < tries; ++i) starts.push_back(all[(i * all.size()) / tries]);
    double bestMin = -1;
    for (double c : starts) {
      std::vector<double> cand = makeCandidates(c, c + L - T - 1.0, level);
      std::vector<Interval> got;
      if (!greedy(c, c + L, T, cand, got)) continue;
      double minLen = INFINITY;
      for (auto& g : got) minLen = std::min(minLen, g.s1 - g.s0);
      if (best.empty() || got.size() < best.size() || (got.size() == best.size() && minLen > bestMin)) {
        best = got;
        bestStart = c;
        bestMin = minLen;
      }
      if (best.size() == 1) break;
    }
  }
  --level;
  if (best.empty())
    throw InputError("ribbon " + rib.label + ": cannot be split into pieces that fit the " +
                     std::to_string((int)o.bedWidth) + "x" + std::to_string((int)o.bedHeight) +
                     " mm bed (is it wider than the bed?)");
  if (level == 1)
    result.warnings.push_back("ribbon " + rib.label + ": crossings too dense for the tabs; some tabs cover a " +
                              "crossing (their cut edges stay clear of it)");
  if (level == 2)
    result.warnings.push_back("ribbon " + rib.label + ": crossings too dense; some splits pass close to crossings");

  const int first = (int)result.pieces.size();
  for (size_t i = 0; i < best.size(); ++i) {
    Piece p;
    PieceCheck c;
    buildPieceGeometry(pr, best[i].s0, best[i].s1, o, p, c);
    if (!c.ok())  // the kerf-grown cut line closed a gap of the strip (spacing >= kerf prevents it)
      result.warnings.push_back("ribbon " + rib.label + ": the kerf-compensated cut line of part " +
                                std::to_string(i + 1) + " is not simple");
    p.ribbon = ribbonIndex;
    p.label = rib.label;
    p.part = (int)i + 1;
    p.parts = (int)best.size();
    p.tab = (closed || i + 1 < best.size()) ? T : 0.0;
    result.pieces.push_back(std::move(p));
  }
  for (size_t i = 0; i + 1 < best.size(); ++i) {
    std::string j = "J" + std::to_string(++joinCounter);
    double b = best[i + 1].s0;
    result.splits.push_back({ribbonIndex, rib.label, j, closed ? std::fmod(b, L) : b, best[i].reason});
    joins.push_back({first + (int)i, b, j, true});
    joins.push_back({first + (int)i + 1, b, j, false});
  }
  if (closed) {
    std::string j = "J" + std::to_string(++joinCounter);
    result.splits.push_back({ribbonIndex, rib.label, j, std::fmod(bestStart + L, L), "closed-loop"});
    joins.push_back({first + (int)best.size() - 1, bestStart + L, j, true});
    joins.push_back({first, bestStart, j, false});
  }
}

}  // namespace detail
}  // namespace weft::fab
