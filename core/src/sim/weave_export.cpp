// Geometry out of a WeaveModel: per-edge normals, rest curvatures, the ribbons of a design
// (rest shape, deformed centreline and normals, crossings with rest arclengths), and the
// crossing-density ribbon widths (reference-notes §3.2). Conventions: weave_model.hpp.
#include <algorithm>
#include <cmath>
#include <string>

#include "weft/sim/weave_model.hpp"

namespace weft::sim {

std::vector<Eigen::Vector3d> WeaveModel::segmentNormals(int s) const {
  const Segment& sg = m_segs[s];
  std::vector<Eigen::Vector3d> out(m_n);
  for (int j = 0; j < m_n; ++j) {
    const Eigen::Vector3d t = (sg.pos[j + 1] - sg.pos[j]).normalized();
    const Eigen::Vector3d r1 = parallelTransport(sg.srcT[j], t, sg.srcR[j]);
    const Eigen::Vector3d r2 = t.cross(r1);
    out[j] = (-std::sin(sg.theta[j]) * r1 + std::cos(sg.theta[j]) * r2).normalized();
  }
  return out;
}

std::vector<double> WeaveModel::segmentRestKappas(int s) const {
  return std::vector<double>(m_segs[s].restKappa.begin() + 1, m_segs[s].restKappa.end() - 1);
}

std::vector<DesignRibbon> WeaveModel::extractRibbons() const {
  const int n = m_n;
  const auto& segs = m_network.segments();
  const auto& crs = m_network.crossings();
  std::vector<DesignRibbon> out;
  int id = 0;
  for (const auto& rb : m_network.ribbons()) {
    DesignRibbon d;
    d.id = id;
    d.label = "R" + std::to_string(id + 1);
    ++id;
    d.closed = rb.closed;
    d.segments = rb.segments;
    double arc = 0;
    auto addEdge = [&](int s, int j, double angle) {
      const Segment& sg = m_segs[s];
      d.restLengths.push_back(sg.restLen[j]);
      d.turningAngles.push_back(angle);
      d.widths.push_back(sg.width[j]);
      d.points.push_back(sg.pos[j]);
      d.normals.push_back(segmentNormals(s)[j]);
      // a crossing at this edge's midpoint?
      for (int e = 0; e < 2; ++e)
        if (sg.end[e].crossing >= 0 && sg.end[e].edge == j) {
          RibbonCrossingRef ref;
          ref.crossing = sg.end[e].crossing;
          ref.edge = int(d.restLengths.size()) - 1;
          ref.arclength = arc + 0.5 * sg.restLen[j];
          ref.over = crs[ref.crossing].offsetSign(sg.end[e].label) > 0;
          d.crossings.push_back(ref);
        }
      arc += sg.restLen[j];
    };
    for (size_t q = 0; q < rb.segments.size(); ++q) {
      const int s = rb.segments[q];
      const Segment& sg = m_segs[s];
      // edge 0 is the previous segment's last edge when the ribbon continues through a crossing
      const bool shared0 = q > 0 || (rb.closed && sg.end[0].crossing >= 0);
      if (!shared0) addEdge(s, 0, 0.0);
      for (int j = 1; j < n; ++j) addEdge(s, j, 2.0 * std::atan(0.5 * sg.restKappa[j]));
    }
    if (!rb.closed && !rb.segments.empty()) d.points.push_back(m_segs[rb.segments.back()].pos[n]);
    (void)segs;
    out.push_back(std::move(d));
  }
  return out;
}


void applyDensityBasedWidths(WeaveModel& model, double s0, double s1) {
  const auto& net = model.network();
  const auto& segs = net.segments();
  const int C = int(net.crossings().size());
  const int n = model.resolution();
  std::vector<double> r(C, 0.0), cnt(C, 0.0);
  std::vector<std::vector<int>> nbr(C);
  for (size_t s = 0; s < segs.size(); ++s) {
    const double L = model.getDesign()[model.restLengthIndex(int(s))];
    const int a = segs[s].startCrossing, b = segs[s].endCrossing;
    for (int c : {a, b})
      if (c >= 0) {
        r[c] += L;
        cnt[c] += 1;
      }
    if (a >= 0 && b >= 0) {
      nbr[a].push_back(b);
      nbr[b].push_back(a);
    }
  }
  for (int c = 0; c < C; ++c) r[c] = cnt[c] > 0 ? r[c] / cnt[c] : 0.0;
  for (int it = 0; it < 10; ++it) {
    std::vector<double> q = r;
    for (int c = 0; c < C; ++c) {
      if (nbr[c].empty()) continue;
      double m = 0;
      for (int o : nbr[c]) m += r[o];
      q[c] = 0.75 * r[c] + 0.25 * m / double(nbr[c].size());
    }
    r = q;
  }
  const double lo = C ? *std::min_element(r.begin(), r.end()) : 0.0;
  const double hi = C ? *std::max_element(r.begin(), r.end()) : 1.0;
  auto scaleAt = [&](int c) {
    const double t = hi > lo ? (r[c] - lo) / (hi - lo) : 0.5;
    return s0 + (s1 - s0) * t;
  };
  const double w = model.material().width;
  for (size_t s = 0; s < segs.size(); ++s) {
    const int a = segs[s].startCrossing, b = segs[s].endCrossing;
    const double sa = a >= 0 ? scaleAt(a) : (b >= 0 ? scaleAt(b) : 1.0);
    const double sb = b >= 0 ? scaleAt(b) : sa;
    std::vector<double> widths(n);
    for (int j = 0; j < n; ++j) {
      // edge midpoint parameter between the two crossing centres (edge 0 and n-1 are on them)
      const double t = std::clamp(double(j) / double(n - 1), 0.0, 1.0);
      widths[j] = w * (sa + (sb - sa) * t);
    }
    model.setEdgeWidths(int(s), widths);
  }
}

}  // namespace weft::sim
