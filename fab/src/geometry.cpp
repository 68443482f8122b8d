// Plane geometry for fabrication (see weft/fab/geometry.hpp): centerline integration, strip
// offsets with miter/round joins, Douglas-Peucker, hulls. Millimetres; double arithmetic.
#include "weft/fab/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace weft::fab {

Box boundingBox(const std::vector<Vec2>& pts) {
  Box b;
  for (const Vec2& p : pts) b.add(p);
  return b;
}

double signedArea(const Polygon& poly) {
  double a = 0;
  for (size_t i = 0, n = poly.size(); i < n; ++i) a += cross(poly[i], poly[(i + 1) % n]);
  return 0.5 * a;
}

double polylineLength(const Polyline& pl) {
  double l = 0;
  for (size_t i = 1; i < pl.size(); ++i) l += (pl[i] - pl[i - 1]).norm();
  return l;
}

Polygon transformed(const Polygon& poly, const Rigid2& m) {
  Polygon out;
  out.reserve(poly.size());
  for (const Vec2& p : poly) out.push_back(m.apply(p));
  return out;
}

Polygon rotated(const Polygon& poly, double angle) { return transformed(poly, Rigid2{angle, {0, 0}}); }

Polygon convexHull(std::vector<Vec2> pts) {
  std::sort(pts.begin(), pts.end(), [](const Vec2& a, const Vec2& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  pts.erase(std::unique(pts.begin(), pts.end(), [](const Vec2& a, const Vec2& b) { return a.x == b.x && a.y == b.y; }),
            pts.end());
  if (pts.size() < 3) return pts;
  Polygon h(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(h[k - 1] - h[k - 2], pts[i] - h[k - 2]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 1] - h[k - 2], pts[i - 1] - h[k - 2]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

Box rotatedBox(const std::vector<Vec2>& pts, double angle) {
  double c = std::cos(angle), s = std::sin(angle);
  Box b;
  for (const Vec2& p : pts) b.add(Vec2(c * p.x - s * p.y, s * p.x + c * p.y));
  return b;
}

double pointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  Vec2 ab = b - a;
  double l2 = dot(ab, ab);
  double t = l2 > 0 ? std::clamp(dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + ab * t)).norm();
}

std::vector<int> simplifyIndices(const Polyline& pl, double tolerance) {
  const int n = (int)pl.size();
  if (n <= 2) {
    std::vector<int> all(n);
    for (int i = 0; i < n; ++i) all[i] = i;
    return all;
  }
  std::vector<char> keep(n, 0);
  keep[0] = keep[n - 1] = 1;
  std::vector<std::pair<int, int>> stack{{0, n - 1}};
  while (!stack.empty()) {
    auto [a, b] = stack.back();
    stack.pop_back();
    double best = -1;
    int bi = -1;
    for (int i = a + 1; i < b; ++i) {
      double d = pointSegmentDistance(pl[i], pl[a], pl[b]);
      if (d > best) best = d, bi = i;
    }
    if (bi >= 0 && best > tolerance) {
      keep[bi] = 1;
      stack.push_back({a, bi});
      stack.push_back({bi, b});
    }
  }
  std::vector<int> idx;
  for (int i = 0; i < n; ++i)
    if (keep[i]) idx.push_back(i);
  return idx;
}

bool pointInPolygon(const Vec2& p, const Polygon& poly) {
  bool in = false;
  for (size_t i = 0, n = poly.size(), j = n - 1; i < n; j = i++) {
    const Vec2 &a = poly[i], &b = poly[j];
    if ((a.y > p.y) != (b.y > p.y)) {
      double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (p.x < x) in = !in;
    }
  }
  return in;
}

Polyline integrateCenterline(const std::vector<double>& lengths, const std::vector<double>& turning, Vec2 start,
                             double heading0) {
  Polyline pl;
  pl.reserve(lengths.size() + 1);
  pl.push_back(start);
  double heading = heading0;
  Vec2 p = start;
  for (size_t k = 0; k < lengths.size(); ++k) {
    heading += k < turning.size() ? turning[k] : 0.0;
    p = p + Vec2(std::cos(heading), std::sin(heading)) * lengths[k];
    pl.push_back(p);
  }
  return pl;
}

std::vector<double> cumulativeLengths(const Polyline& pl) {
  std::vector<double> cum(pl.size(), 0.0);
  for (size_t i = 1; i < pl.size(); ++i) cum[i] = cum[i - 1] + (pl[i] - pl[i - 1]).norm();
  return cum;
}

Vec2 pointAtArclength(const Polyline& pl, const std::vector<double>& cum, double s, Vec2* tangent) {
  if (pl.size() < 2) {
    if (tangent) *tangent = {1, 0};
    return pl.empty() ? Vec2() : pl[0];
  }
  s = std::clamp(s, 0.0, cum.back());
  size_t k = std::upper_bound(cum.begin(), cum.end(), s) - cum.begin();
  k = std::clamp<size_t>(k, 1, pl.size() - 1);
  double len = cum[k] - cum[k - 1];
  double t = len > 0 ? (s - cum[k - 1]) / len : 0.0;
  if (tangent) *tangent = normalized(pl[k] - pl[k - 1]);
  return pl[k - 1] + (pl[k] - pl[k - 1]) * t;
}

namespace {

struct OffsetLine {
  Vec2 p, u;  // a point on the offset line and the edge direction
  Vec2 start;
  double hw;
};

bool intersectLines(const Vec2& p, const Vec2& u, const Vec2& q, const Vec2& v, Vec2& x) {
  double d = cross(u, v);
  if (std::fabs(d) < 1e-12) return false;
  double t = cross(q - p, v) / d;
  x = p + u * t;
  return true;
}

// One side of the strip: sigma = +1 left of the centerline, -1 right. Returns the side polyline
// from the start cap to the end cap.
Polyline offsetSide(const Polyline& c, const std::vector<double>& hw, double sigma, const OffsetOptions& opt) {
  const size_t m = c.size() - 1;
  // Each stacked entry is one offset line and the points emitted after its start (joins).
  struct Entry {
    OffsetLine line;
    std::vector<Vec2> tail;  // join points between this line and the next (filled when joining)
  };
  std::vector<Entry> st;
  for (size_t k = 0; k < m; ++k) {
    Vec2 u = normalized(c[k + 1] - c[k]);
    Vec2 nrm = perpCcw(u) * sigma;
    OffsetLine L{c[k] + nrm * hw[k], u, c[k] + nrm * hw[k], hw[k]};
    if (st.empty()) {
      st.push_back({L, {}});
      continue;
    }
    for (;;) {
      Entry& top = st.back();
      const Vec2& uj = top.line.u;
      double sn = cross(uj, u), cs = dot(uj, u);
      const Vec2& vtx = c[k];
      if (std::fabs(sn) < 1e-9 && cs > 0) {  // collinear: continue, or step between widths
        top.tail.clear();
        if (std::fabs(top.line.hw - L.hw) > 1e-12) top.tail.push_back(vtx + perpCcw(uj) * sigma * top.line.hw);
        L.start = vtx + nrm * L.hw;
        break;
      }
      bool inner = sigma * sn > 0 && cs > -0.999999;
      Vec2 x;
      bool ok = intersectLines(top.line.p, uj, L.p, u, x);
      const bool within = ok && dot(x - top.line.start, uj) >= 0 && dot(c[k + 1] + nrm * L.hw - x, u) >= 0;
      const double hmax = std::max(top.line.hw, L.hw);
      // No fold possible at this vertex: the turn radius exceeds the half-width on both edges.
      const bool noFold = std::fabs(sn) * hmax < 0.5 * std::min((c[k] - c[k - 1]).norm(), (c[k + 1] - c[k]).norm());
      // The width change dominates the join where it exceeds the inner miter's own setback.
      const bool widthDominates = std::fabs(top.line.hw - L.hw) > hmax * (1 - cs);
      if (inner && ok && std::fabs(top.line.hw - L.hw) > 1e-12 && noFold && widthDominates &&
          (!within || (x - vtx).norm() > opt.miterLimit * hmax)) {
        // Different widths at a slight inner turn: the offset lines meet far from the vertex
        // (width step / turn), possibly behind the top line's start, so join by a step across
        // the vertex normals instead.
        top.tail.clear();
        top.tail.push_back(vtx + perpCcw(uj) * sigma * top.line.hw);
        L.start = vtx + nrm * L.hw;
        break;
      }
      if (inner && ok) {
        // The join lies before the top line's own start: that segment vanished (a fold of the
        // inner side); drop it and join its predecessor directly, as the offset envelope does.
        if (st.size() > 1 && dot(x - top.line.start, uj) < 0) {
          st.pop_back();
          continue;
        }
        top.tail.clear();
        L.start = x;
        break;
      }
      // Outer side (or a reversal): miter if short enough, else a circumscribed round join.
      // (With different widths the offset lines may meet behind the top line's start or past
      // the next edge, however slight the turn: a step there, which the round join makes.)
      top.tail.clear();
      if (ok && !inner && within && (x - vtx).norm() <= opt.miterLimit * hmax) {
        L.start = x;
        break;
      }
      Vec2 n0 = perpCcw(uj) * sigma, n1 = nrm;
      double a0 = std::atan2(n0.y, n0.x), a1 = std::atan2(n1.y, n1.x);
      double da = a1 - a0;
      // Sweep the outer way: for sigma*turn < 0 the normal turns clockwise seen from the side.
      while (da > M_PI) da -= 2 * M_PI;
      while (da < -M_PI) da += 2 * M_PI;
      if (std::fabs(std::fabs(da) - M_PI) < 1e-9) da = (sigma > 0 ? -M_PI : M_PI);
      int steps = std::max(1, (int)std::ceil(std::fabs(da) / opt.roundStep));
      double step = da / steps;
      double rc = hmax / std::cos(0.5 * std::fabs(step));
      top.tail.push_back(vtx + n0 * top.line.hw);
      // Vertices of the circumscribed polygon sit at the mid-angles of the steps.
      for (int i = 0; i < steps; ++i) {
        double a = a0 + step * (i + 0.5);
        top.tail.push_back(vtx + Vec2(std::cos(a), std::sin(a)) * rc);
      }
      L.start = vtx + n1 * L.hw;
      break;
    }
    st.push_back({L, {}});
  }
  Polyline side;
  side.reserve(st.size() * 2 + 2);
  for (const Entry& e : st) {
    side.push_back(e.line.start);
    for (const Vec2& t : e.tail) side.push_back(t);
  }
  Vec2 uEnd = normalized(c[m] - c[m - 1]);
  side.push_back(c[m] + perpCcw(uEnd) * sigma * hw[m - 1]);
  return side;
}

}  // namespace

Polygon offsetStrip(const Polyline& cIn, const std::vector<double>& hwIn, const OffsetOptions& opt) {
  // Drop zero-length edges (they have no direction).
  Polyline c;
  std::vector<double> hw;
  c.push_back(cIn.front());
  for (size_t k = 0; k + 1 < cIn.size(); ++k) {
    if ((cIn[k + 1] - c.back()).norm() <= 1e-12) {
      if (!hw.empty()) hw.back() = std::max(hw.back(), hwIn[k]);
      continue;
    }
    c.push_back(cIn[k + 1]);
    hw.push_back(hwIn[k]);
  }
  if (c.size() < 2) return {};
  if (opt.squareCapCoversDisk || opt.capStart >= 0 || opt.capEnd >= 0) {
    Vec2 u0 = normalized(c[1] - c[0]), u1 = normalized(c.back() - c[c.size() - 2]);
    const double e0 = opt.capStart >= 0 ? opt.capStart : opt.squareCapCoversDisk ? hw.front() : 0;
    const double e1 = opt.capEnd >= 0 ? opt.capEnd : opt.squareCapCoversDisk ? hw.back() : 0;
    if (e0 > 1e-12) {
      c.insert(c.begin(), c.front() - u0 * e0);
      hw.insert(hw.begin(), hw.front());
    }
    if (e1 > 1e-12) {
      c.push_back(c.back() + u1 * e1);
      hw.push_back(hw.back());
    }
  }
  Polyline left = offsetSide(c, hw, +1, opt), right = offsetSide(c, hw, -1, opt);
  Polygon poly = right;
  for (auto it = left.rbegin(); it != left.rend(); ++it) poly.push_back(*it);
  // Remove exact duplicates (consecutive).
  Polygon clean;
  for (const Vec2& p : poly)
    if (clean.empty() || (p - clean.back()).norm() > 1e-12) clean.push_back(p);
  while (clean.size() > 1 && (clean.front() - clean.back()).norm() <= 1e-12) clean.pop_back();
  return clean;
}

}  // namespace weft::fab
