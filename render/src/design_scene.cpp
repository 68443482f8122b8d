// Design -> ribbon box meshes, crossing geometry and colour schemes (see design_scene.hpp).
#include "weft/render/design_scene.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace weft::render {

namespace {

Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& t) {
  Eigen::Vector3d a = std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return t.cross(a).normalized();
}

int edgeCount(const DesignRibbon& r) {
  int n = static_cast<int>(r.points.size());
  return r.closed ? n : std::max(0, n - 1);
}

// Unit tangent of edge k of a display centerline.
Eigen::Vector3d edgeTangent(const std::vector<Eigen::Vector3d>& pts, bool closed, int k) {
  int n = static_cast<int>(pts.size());
  Eigen::Vector3d d = pts[(k + 1) % n] - pts[k];
  (void)closed;
  double len = d.norm();
  return len > 0 ? Eigen::Vector3d(d / len) : Eigen::Vector3d::UnitX();
}

}  // namespace

std::vector<Eigen::Vector3d> DesignGeometry::allPoints() const {
  std::vector<Eigen::Vector3d> out;
  for (const auto& r : ribbons) out.insert(out.end(), r.points.begin(), r.points.end());
  return out;
}

DesignGeometry buildDesignGeometry(const Design& design) {
  DesignGeometry g;
  const int nr = static_cast<int>(design.ribbons.size());
  for (int i = 0; i < nr; ++i) g.ribbonIndexById[design.ribbons[i].id] = i;
  double wsum = 0;
  long wn = 0;
  for (const auto& r : design.ribbons)
    for (double w : r.widths)
      if (w > 0 && std::isfinite(w)) wsum += w, ++wn;
  g.meanWidth = wn ? wsum / wn : 0;
  if (g.meanWidth <= 0) {  // no widths: a tenth of the mean edge length
    double lsum = 0;
    long ln = 0;
    for (const auto& r : design.ribbons)
      for (int k = 0; k < edgeCount(r); ++k)
        lsum += (r.points[(k + 1) % r.points.size()] - r.points[k]).norm(), ++ln;
    g.meanWidth = ln ? 2.0 * lsum / ln : 1.0;
  }
  g.thickness = design.thickness > 0 ? design.thickness : 0.07 * g.meanWidth;
  const double h = g.thickness;

  // Display centerlines start as the design's, with cumulative arclength.
  g.ribbons.resize(nr);
  for (int i = 0; i < nr; ++i) {
    const DesignRibbon& dr = design.ribbons[i];
    RibbonGeometry& rg = g.ribbons[i];
    rg.closed = dr.closed;
    rg.points = dr.points;
    // Topology-only designs are polylines through the graph nodes, with kinks at every crossing
    // edge; drawn as boxes wider than ten edges the kinks fold the inner side into notches. For
    // display only, smooth such centerlines over about half a width (endpoints of open ribbons
    // stay; a circle of 50 edges shrinks by well under 1%).
    const int n = static_cast<int>(rg.points.size());
    if (design.stage == "topology" && n > 2) {
      double len = 0;
      for (int k = 0; k + 1 < n; ++k) len += (rg.points[k + 1] - rg.points[k]).norm();
      double meanEdge = len / (n - 1);
      double w = 0;
      for (double x : dr.widths) w += x;
      w = dr.widths.empty() ? 0 : w / dr.widths.size();
      int iterations = std::clamp(static_cast<int>(std::pow(0.5 * w / std::max(meanEdge, 1e-12), 2)), 0, 200);
      std::vector<Eigen::Vector3d> next(n);
      for (int it = 0; it < iterations; ++it) {
        for (int v = 0; v < n; ++v) {
          if (!rg.closed && (v == 0 || v == n - 1)) {
            next[v] = rg.points[v];
            continue;
          }
          const Eigen::Vector3d& a = rg.points[(v - 1 + n) % n];
          const Eigen::Vector3d& b = rg.points[(v + 1) % n];
          next[v] = 0.25 * a + 0.5 * rg.points[v] + 0.25 * b;
        }
        rg.points.swap(next);
      }
    }
    rg.arclength.assign(rg.points.size(), 0.0);
    for (size_t k = 1; k < rg.points.size(); ++k)
      rg.arclength[k] = rg.arclength[k - 1] + (rg.points[k] - rg.points[k - 1]).norm();
  }

  // Crossings: where each ribbon meets each crossing (ribbon index, edge, over flag).
  struct Hit {
    int ribbon, edge;
    bool over;
  };
  std::vector<std::vector<Hit>> hits(design.crossings.size());
  std::map<int, int> crossingIndexById;
  for (size_t c = 0; c < design.crossings.size(); ++c) crossingIndexById[design.crossings[c].id] = int(c);
  for (int i = 0; i < nr; ++i)
    for (const auto& ref : design.ribbons[i].crossings) {
      auto it = crossingIndexById.find(ref.crossing);
      if (it == crossingIndexById.end()) continue;
      if (ref.edge < 0 || ref.edge >= edgeCount(design.ribbons[i])) continue;
      hits[it->second].push_back({i, ref.edge, ref.over});
    }
  auto edgeMid = [&](int ribbon, int edge) {
    const auto& p = g.ribbons[ribbon].points;
    return Eigen::Vector3d(0.5 * (p[edge] + p[(edge + 1) % p.size()]));
  };
  auto edgeMidArclength = [&](int ribbon, int edge) {
    const auto& rg = g.ribbons[ribbon];
    size_t n = rg.points.size();
    double len = (rg.points[(edge + 1) % n] - rg.points[edge]).norm();
    return rg.arclength[edge] + 0.5 * len;
  };

  // Visual over/under separation where the centerlines are closer than one thickness.
  std::vector<std::vector<Eigen::Vector3d>> shift(nr);
  for (int i = 0; i < nr; ++i) shift[i].assign(g.ribbons[i].points.size(), Eigen::Vector3d::Zero());
  const double bumpRadius = 1.5 * g.meanWidth;
  g.crossings.resize(design.crossings.size());
  for (size_t c = 0; c < design.crossings.size(); ++c) {
    const DesignCrossing& dc = design.crossings[c];
    CrossingGeometry& cg = g.crossings[c];
    cg.id = dc.id;
    cg.normal = dc.normal.norm() > 0 ? dc.normal.normalized() : Eigen::Vector3d::UnitZ();
    cg.centre = dc.position;
    cg.passthrough = dc.type == 0;
    if (hits[c].size() != 2) continue;
    const Hit& a = hits[c][0];
    const Hit& b = hits[c][1];
    const Hit* over = a.over ? &a : (b.over ? &b : nullptr);
    const Hit* under = over == &a ? &b : &a;
    if (!over || over == under || (a.over && b.over)) continue;  // inconsistent flags: no bump
    cg.overRibbon = over->ribbon;
    cg.underRibbon = under->ribbon;
    if (cg.passthrough) continue;
    double gap = (edgeMid(over->ribbon, over->edge) - edgeMid(under->ribbon, under->edge)).dot(cg.normal);
    // Aim for 1.4 thicknesses between centerlines: the faces then keep a hairline of air and
    // never z-fight or poke through each other on curved ribbons.
    double deficit = 1.4 * h - gap;
    if (deficit <= 0.05 * h) continue;
    for (int side = 0; side < 2; ++side) {
      const Hit& hit = side == 0 ? *over : *under;
      double sign = side == 0 ? 0.5 : -0.5;
      RibbonGeometry& rg = g.ribbons[hit.ribbon];
      double s0 = edgeMidArclength(hit.ribbon, hit.edge);
      double total = rg.arclength.empty() ? 0 : rg.arclength.back();
      if (rg.closed && rg.points.size() > 1) total += (rg.points.front() - rg.points.back()).norm();
      for (size_t k = 0; k < rg.points.size(); ++k) {
        double ds = std::abs(rg.arclength[k] - s0);
        if (rg.closed) ds = std::min(ds, total - ds);
        if (ds >= bumpRadius) continue;
        double q = ds / bumpRadius;
        double f = (1 - q * q) * (1 - q * q);
        shift[hit.ribbon][k] += sign * deficit * f * cg.normal;
      }
    }
  }
  for (int i = 0; i < nr; ++i)
    for (size_t k = 0; k < g.ribbons[i].points.size(); ++k) g.ribbons[i].points[k] += shift[i][k];
  for (size_t c = 0; c < design.crossings.size(); ++c)
    if (hits[c].size() == 2)
      g.crossings[c].centre =
          0.5 * (edgeMid(hits[c][0].ribbon, hits[c][0].edge) + edgeMid(hits[c][1].ribbon, hits[c][1].edge));

  // Averaged vertex frames.
  for (int i = 0; i < nr; ++i) {
    const DesignRibbon& dr = design.ribbons[i];
    RibbonGeometry& rg = g.ribbons[i];
    const int n = static_cast<int>(rg.points.size());
    const int ne = edgeCount(dr);
    rg.d1.assign(n, Eigen::Vector3d::UnitX());
    rg.d2.assign(n, Eigen::Vector3d::UnitZ());
    rg.halfWidth.assign(n, 0.5 * g.meanWidth);
    if (ne == 0) continue;
    std::vector<Eigen::Vector3d> te(ne), ne2(ne);
    std::vector<double> we(ne);
    for (int k = 0; k < ne; ++k) {
      te[k] = edgeTangent(rg.points, rg.closed, k);
      Eigen::Vector3d nk = k < int(dr.normals.size()) ? dr.normals[k] : Eigen::Vector3d::Zero();
      nk -= te[k] * nk.dot(te[k]);
      if (nk.norm() < 1e-9) nk = k > 0 ? ne2[k - 1] : anyPerpendicular(te[k]);
      ne2[k] = nk.normalized();
      if (k > 0 && ne2[k].dot(ne2[k - 1]) < 0) ne2[k] = -ne2[k];  // keep the band from flipping
      double wk = k < int(dr.widths.size()) ? dr.widths[k] : g.meanWidth;
      we[k] = (wk > 0 && std::isfinite(wk)) ? wk : g.meanWidth;
    }
    for (int v = 0; v < n; ++v) {
      int prev = v - 1, next = v;
      if (rg.closed) prev = (v - 1 + ne) % ne;
      if (next >= ne) next = -1;
      Eigen::Vector3d t = Eigen::Vector3d::Zero(), d2 = Eigen::Vector3d::Zero();
      double w = 0;
      int cnt = 0;
      for (int e : {prev, next}) {
        if (e < 0) continue;
        t += te[e];
        Eigen::Vector3d ne = ne2[e];
        if (cnt > 0 && ne.dot(d2) < 0) ne = -ne;
        d2 += ne;
        w += we[e];
        ++cnt;
      }
      if (t.norm() < 1e-12) t = te[std::max(0, std::min(v, ne - 1))];
      t.normalize();
      d2 -= t * d2.dot(t);
      if (d2.norm() < 1e-12) d2 = anyPerpendicular(t);
      d2.normalize();
      rg.d2[v] = d2;
      rg.d1[v] = d2.cross(t).normalized();
      rg.halfWidth[v] = 0.5 * w / std::max(cnt, 1);
    }
    // A topology-only design has one constant normal per segment and the crossing's normal on
    // the crossing edge: jumps of 10-20 degrees within one short edge, which draw as notches on a
    // ribbon ten edges wide. For display only, diffuse such normals over about half a width.
    if (design.stage == "topology" && n > 2) {
      double meanEdge = rg.arclength.back() / std::max(1, n - 1);
      int iterations = std::clamp(static_cast<int>(std::pow(0.5 * g.meanWidth / std::max(meanEdge, 1e-12), 2)), 0, 200);
      std::vector<Eigen::Vector3d> d2 = rg.d2, next(n);
      for (int it = 0; it < iterations; ++it) {
        for (int v = 0; v < n; ++v) {
          int a = v - 1, b = v + 1;
          if (rg.closed) a = (a + n) % n, b = b % n;
          Eigen::Vector3d sum = 2 * d2[v];
          if (a >= 0) sum += d2[a].dot(d2[v]) < 0 ? -d2[a] : d2[a];
          if (b < n) sum += d2[b].dot(d2[v]) < 0 ? -d2[b] : d2[b];
          next[v] = sum;
        }
        d2.swap(next);
      }
      for (int v = 0; v < n; ++v) {
        Eigen::Vector3d t = rg.d1[v].cross(rg.d2[v]);  // the vertex tangent
        Eigen::Vector3d nv = d2[v] - t * d2[v].dot(t);
        if (nv.norm() < 1e-9) continue;
        rg.d2[v] = nv.normalized();
        rg.d1[v] = rg.d2[v].cross(t).normalized();
      }
    }
  }
  return g;
}

MeshBuffer ribbonMesh(const DesignGeometry& geometry, int ribbon, const RibbonColorFn& color) {
  MeshBuffer m;
  const RibbonGeometry& rg = geometry.ribbons[ribbon];
  const int n = static_cast<int>(rg.points.size());
  if (n < 2) return m;
  const double hh = 0.5 * geometry.thickness;
  const int segs = rg.closed ? n : n - 1;
  auto corner = [&](int v, double s1, double s2) {
    return Eigen::Vector3d(rg.points[v] + s1 * rg.halfWidth[v] * rg.d1[v] + s2 * hh * rg.d2[v]);
  };
  auto addTri = [&](uint32_t a, uint32_t b, uint32_t c, const Eigen::Vector3f& outward) {
    Eigen::Vector3f fn = (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
    if (fn.dot(outward) < 0) std::swap(b, c);
    m.indices.insert(m.indices.end(), {a, b, c});
  };
  // Four sides: (+d2 top, -d2 bottom, +d1, -d1), each a strip of two vertices per centerline vertex.
  const double sideA[4][2] = {{1, 1}, {1, -1}, {1, 1}, {-1, 1}};
  const double sideB[4][2] = {{-1, 1}, {-1, -1}, {1, -1}, {-1, -1}};
  for (int side = 0; side < 4; ++side) {
    uint32_t base = static_cast<uint32_t>(m.positions.size());
    for (int v = 0; v < n; ++v) {
      Eigen::Vector3d nrm = side == 0 ? rg.d2[v] : side == 1 ? -rg.d2[v] : side == 2 ? rg.d1[v] : -rg.d1[v];
      for (const auto* s : {sideA[side], sideB[side]}) {
        Eigen::Vector3d p = corner(v, s[0], s[1]);
        m.positions.push_back(p.cast<float>());
        m.normals.push_back(nrm.cast<float>());
        m.colors.push_back(color(ribbon, v, p));
      }
    }
    for (int k = 0; k < segs; ++k) {
      int k1 = (k + 1) % n;
      uint32_t a0 = base + 2 * k, b0 = a0 + 1, a1 = base + 2 * k1, b1 = a1 + 1;
      Eigen::Vector3f out = m.normals[a0] + m.normals[a1];
      addTri(a0, b0, b1, out);
      addTri(a0, b1, a1, out);
    }
  }
  if (!rg.closed) {
    for (int end = 0; end < 2; ++end) {
      int v = end == 0 ? 0 : n - 1;
      Eigen::Vector3d t = rg.d1[v].cross(rg.d2[v]);  // = tangent
      if (end == 0) t = -t;
      uint32_t base = static_cast<uint32_t>(m.positions.size());
      const double cs[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
      for (const auto& c : cs) {
        Eigen::Vector3d p = corner(v, c[0], c[1]);
        m.positions.push_back(p.cast<float>());
        m.normals.push_back(t.cast<float>());
        m.colors.push_back(color(ribbon, v, p));
      }
      addTri(base, base + 1, base + 2, t.cast<float>());
      addTri(base, base + 2, base + 3, t.cast<float>());
    }
  }
  return m;
}

MeshBuffer targetMesh(const TriangleMesh& mesh, const Eigen::Vector4f& rgba) {
  MeshBuffer m;
  m.translucent = true;
  m.castsShadow = false;
  const int nv = static_cast<int>(mesh.V.rows());
  std::vector<Eigen::Vector3d> vn(nv, Eigen::Vector3d::Zero());
  for (int f = 0; f < mesh.F.rows(); ++f) {
    Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    Eigen::Vector3d fn = (b - a).cross(c - a);  // area weighted
    for (int k = 0; k < 3; ++k) vn[mesh.F(f, k)] += fn;
  }
  for (int v = 0; v < nv; ++v) {
    m.positions.push_back(mesh.V.row(v).transpose().cast<float>());
    Eigen::Vector3d n = vn[v].norm() > 0 ? vn[v].normalized() : Eigen::Vector3d::UnitZ();
    m.normals.push_back(n.cast<float>());
    m.colors.push_back(rgba);
  }
  for (int f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) m.indices.push_back(static_cast<uint32_t>(mesh.F(f, k)));
  return m;
}

std::vector<std::vector<int>> crossingCounts(const Design& design) {
  const int nr = static_cast<int>(design.ribbons.size());
  std::map<int, int> byId;
  for (int i = 0; i < nr; ++i) byId[design.ribbons[i].id] = i;
  std::vector<std::vector<int>> c(nr, std::vector<int>(nr, 0));
  for (const auto& x : design.crossings) {
    auto a = byId.find(x.ribbonA), b = byId.find(x.ribbonB);
    if (a == byId.end() || b == byId.end()) continue;
    if (a->second == b->second) {
      c[a->second][a->second] += 1;
    } else {
      c[a->second][b->second] += 1;
      c[b->second][a->second] += 1;
    }
  }
  return c;
}

std::vector<Eigen::Vector3f> ribbonPalette(const Design& design) {
  // A 12-colour qualitative palette (hues spread, mid lightness, readable under shading).
  static const Eigen::Vector3f kPalette[] = {
      {0.90f, 0.37f, 0.20f}, {0.20f, 0.50f, 0.80f}, {0.35f, 0.70f, 0.30f}, {0.95f, 0.72f, 0.15f},
      {0.58f, 0.37f, 0.70f}, {0.15f, 0.70f, 0.70f}, {0.85f, 0.35f, 0.60f}, {0.55f, 0.40f, 0.25f},
      {0.60f, 0.80f, 0.95f}, {0.70f, 0.85f, 0.35f}, {0.95f, 0.60f, 0.55f}, {0.35f, 0.35f, 0.55f}};
  const int kCount = 12;
  const int nr = static_cast<int>(design.ribbons.size());
  auto counts = crossingCounts(design);
  std::vector<int> order(nr);
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> degree(nr, 0);
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < nr; ++j)
      if (j != i && counts[i][j] > 0) ++degree[i];
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return degree[a] > degree[b]; });
  std::vector<int> colorOf(nr, -1), used(kCount, 0);
  for (int i : order) {
    // Prefer a colour no crossing neighbour has; among those the least used; else the colour
    // shared with the fewest crossings.
    std::vector<int> clash(kCount, 0);
    for (int j = 0; j < nr; ++j)
      if (j != i && colorOf[j] >= 0) clash[colorOf[j]] += counts[i][j];
    int best = 0;
    for (int c = 1; c < kCount; ++c)
      if (clash[c] < clash[best] || (clash[c] == clash[best] && used[c] < used[best])) best = c;
    colorOf[i] = best;
    ++used[best];
  }
  std::vector<Eigen::Vector3f> out(nr);
  for (int i = 0; i < nr; ++i) out[i] = kPalette[colorOf[i]];
  return out;
}

Eigen::Vector3f viridis(double t) {
  // matplotlib's viridis sampled at t = 0, 0.1, ..., 1 (linear interpolation in between).
  static const float kStops[11][3] = {
      {0.267f, 0.005f, 0.329f}, {0.283f, 0.141f, 0.458f}, {0.254f, 0.265f, 0.530f},
      {0.207f, 0.372f, 0.553f}, {0.164f, 0.471f, 0.558f}, {0.128f, 0.567f, 0.551f},
      {0.135f, 0.659f, 0.518f}, {0.267f, 0.749f, 0.441f}, {0.478f, 0.821f, 0.318f},
      {0.741f, 0.873f, 0.150f}, {0.993f, 0.906f, 0.144f}};
  if (!std::isfinite(t)) t = 0;
  t = std::clamp(t, 0.0, 1.0);
  double x = t * 10;
  int i = std::min(9, static_cast<int>(x));
  float f = static_cast<float>(x - i);
  return Eigen::Vector3f(kStops[i][0] * (1 - f) + kStops[i + 1][0] * f,
                         kStops[i][1] * (1 - f) + kStops[i + 1][1] * f,
                         kStops[i][2] * (1 - f) + kStops[i + 1][2] * f);
}

}  // namespace weft::render
