// Topology design (see weft/topology_design.hpp).
#include "weft/topology_design.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace weft {

double signedAngleAbout(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& n) {
  Eigen::Vector3d pa = a - a.dot(n) * n, pb = b - b.dot(n) * n;
  return std::atan2(pa.cross(pb).dot(n), pa.dot(pb));
}

Design makeTopologyDesign(const RibbonNetwork& net, const TopologyDesignOptions& o) {
  Design d;
  d.stage = "topology";
  d.resolution = std::max(5, o.resolution);
  const int n = d.resolution;
  const double width = o.width > 0 ? o.width : net.medianEdgeLength() / 3.0;
  d.thickness = o.thickness > 0 ? o.thickness : 0.07 * width;
  double extent = o.extent.maxCoeff();
  d.mmPerUnit = o.mmPerUnit > 0 ? o.mmPerUnit : (extent > 0 ? o.sizeMm / extent : 1.0);
  d.bboxDiagonal = o.bboxDiagonal;
  d.inputs = o.inputs;
  d.parameters = {{"width", width}, {"thickness", d.thickness}, {"resolution", n}};

  const auto& segs = net.segments();
  const auto& crs = net.crossings();
  const auto& g = net.graph();
  for (size_t c = 0; c < crs.size(); ++c) {
    DesignCrossing dc;
    dc.id = (int)c;
    dc.node = crs[c].node;
    dc.position = crs[c].position;
    dc.normal = crs[c].normal;
    dc.ribbonA = crs[c].ribbon[kLabelA];
    dc.ribbonB = crs[c].ribbon[kLabelB];
    dc.type = static_cast<int>(crs[c].type);
    d.crossings.push_back(dc);
  }

  // Terminal (joint) edge length at a crossing: the shorter incident graph edge / (n - 1).
  auto jointEdgeLength = [&](int crossing, int label) {
    const Crossing& c = crs[crossing];
    double len = 1e300;
    for (int s : {c.incoming[label], c.outgoing[label]})
      if (s >= 0) len = std::min(len, (g.nodes[segs[s].endNode] - g.nodes[segs[s].startNode]).norm() / (n - 1));
    return len;
  };

  for (size_t ri = 0; ri < net.ribbons().size(); ++ri) {
    const Ribbon& rib = net.ribbons()[ri];
    DesignRibbon dr;
    dr.id = (int)ri;
    dr.label = "R" + std::to_string(ri + 1);
    dr.closed = rib.closed;
    dr.segments = rib.segments;
    // Vertices of every segment's rod (n + 1 each), then drop shared joint edges.
    std::vector<Eigen::Vector3d> pts, flat;  // woven (offset by over/under) and unoffset
    std::vector<Eigen::Vector3d> vnormal;  // per vertex, interpolated crossing normal
    struct Mark { int crossing; int label; size_t edge; };
    std::vector<Mark> marks;
    for (size_t k = 0; k < rib.segments.size(); ++k) {
      const RibbonSegment& s = segs[rib.segments[k]];
      Eigen::Vector3d a = g.nodes[s.startNode], b = g.nodes[s.endNode];
      Eigen::Vector3d dir = (b - a).normalized();
      Eigen::Vector3d na = s.startCrossing >= 0 ? crs[s.startCrossing].normal : Eigen::Vector3d::Zero();
      Eigen::Vector3d nb = s.endCrossing >= 0 ? crs[s.endCrossing].normal : Eigen::Vector3d::Zero();
      if (na.isZero()) na = nb;
      if (nb.isZero()) nb = na;
      if (na.isZero()) na = nb = (dir.cross(Eigen::Vector3d::UnitZ()).norm() > 0.1 ? dir.cross(Eigen::Vector3d::UnitZ()) : dir.cross(Eigen::Vector3d::UnitX())).normalized();
      // terminal edge endpoints (offset by +-thickness/2 along the normal for over/under)
      Eigen::Vector3d s0, s1, e0, e1;
      Eigen::Vector3d offStart = Eigen::Vector3d::Zero(), offEnd = Eigen::Vector3d::Zero();
      auto terminal = [&](int crossing, int label, const Eigen::Vector3d& at, Eigen::Vector3d& p, Eigen::Vector3d& q,
                          Eigen::Vector3d& off) {
        const Crossing& c = crs[crossing];
        double len = jointEdgeLength(crossing, label);
        Eigen::Vector3d t = c.tangent[label];
        off = 0.5 * d.thickness * c.offsetSign(label) * c.normal;
        p = at - 0.5 * len * t;
        q = at + 0.5 * len * t;
      };
      double h = (b - a).norm() / (n - 1);
      if (s.startCrossing >= 0) terminal(s.startCrossing, s.startLabel, a, s0, s1, offStart);
      else { s0 = a; s1 = a + h * dir; }
      if (s.endCrossing >= 0) terminal(s.endCrossing, s.endLabel, b, e0, e1, offEnd);
      else { e0 = b - h * dir; e1 = b; }
      std::vector<Eigen::Vector3d> rod(n + 1);
      rod[0] = s0; rod[1] = s1; rod[n - 1] = e0; rod[n] = e1;
      for (int i = 2; i <= n - 2; ++i) {
        double u = double(i - 1) / double(n - 2);
        rod[i] = (1 - u) * s1 + u * e0;
      }
      // over/under offset: full at the terminal edges, blended linearly in between
      std::vector<Eigen::Vector3d> off(n + 1);
      off[0] = off[1] = offStart;
      off[n - 1] = off[n] = offEnd;
      for (int i = 2; i <= n - 2; ++i) {
        double u = double(i - 1) / double(n - 2);
        off[i] = (1 - u) * offStart + u * offEnd;
      }
      // Keep edges 0..n-2 (edge 0 = the joint edge at the start); the last segment of an open
      // ribbon also keeps edge n-1.
      bool last = (k + 1 == rib.segments.size());
      int keepEdges = (last && !rib.closed) ? n : n - 1;
      if (s.startCrossing >= 0) marks.push_back({s.startCrossing, s.startLabel, pts.size()});
      for (int i = 0; i < keepEdges; ++i) {
        flat.push_back(rod[i]);
        pts.push_back(rod[i] + off[i]);
        double u = double(i) / n;
        vnormal.push_back(((1 - u) * na + u * nb).normalized());
      }
      if (last && !rib.closed) {
        if (s.endCrossing >= 0) marks.push_back({s.endCrossing, s.endLabel, pts.size() - 1});
        flat.push_back(rod[n]);
        pts.push_back(rod[n] + off[n]);
        vnormal.push_back(nb);
      }
    }
    const size_t ne = rib.closed ? pts.size() : pts.size() - 1;
    auto edgeVec = [&](size_t e) { return (flat[(e + 1) % flat.size()] - flat[e]).eval(); };
    for (size_t e = 0; e < ne; ++e) {
      Eigen::Vector3d t = edgeVec(e);
      dr.restLengths.push_back(t.norm());
      dr.widths.push_back(width);
      Eigen::Vector3d nrm = (vnormal[e] + vnormal[(e + 1) % vnormal.size()]).normalized();
      nrm = (nrm - nrm.dot(t.normalized()) * t.normalized()).normalized();
      dr.normals.push_back(nrm);
    }
    for (size_t e = 0; e < ne; ++e) {
      if (e == 0 && !rib.closed) { dr.turningAngles.push_back(0.0); continue; }
      size_t prev = (e + ne - 1) % ne;
      Eigen::Vector3d axis = (dr.normals[prev] + dr.normals[e]).normalized();
      dr.turningAngles.push_back(signedAngleAbout(edgeVec(prev), edgeVec(e), axis));
    }
    std::vector<double> startArc(ne + 1, 0.0);
    for (size_t e = 0; e < ne; ++e) startArc[e + 1] = startArc[e] + dr.restLengths[e];
    for (auto& m : marks) {
      RibbonCrossingRef ref;
      ref.crossing = m.crossing;
      ref.edge = (int)m.edge;
      ref.arclength = startArc[m.edge] + 0.5 * dr.restLengths[m.edge];
      ref.over = crs[m.crossing].offsetSign(m.label) > 0;
      dr.crossings.push_back(ref);
    }
    dr.points = std::move(pts);
    d.ribbons.push_back(std::move(dr));
  }
  return d;
}

}  // namespace weft
