// WeaveModel's initial state (reference-notes §1.2): straight ribbons between the graph nodes,
// joints at the crossings with their source frames, the DoF layout (free vertices then free
// thetas per segment, then 9 per crossing), time-parallel source frames with a min-twist theta
// interpolation between the ends, and the fixed linear map from the per-segment rest lengths L_s
// to the per-edge rest lengths (reference-notes §2.3). Conventions: weave_model.hpp.
#include "weft/sim/weave_model.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/joint_map.hpp"

namespace weft::sim {

using jointmap::anyPerpendicular;
using jointmap::JointEndConst;
using jointmap::jointMapT;

void WeaveModel::buildInitialState() {
  const int n = m_n;
  const auto& segs = m_network.segments();
  const auto& crs = m_network.crossings();
  const auto& nodes = m_network.graph().nodes;
  m_segs.assign(segs.size(), Segment());
  m_joints.assign(crs.size(), Joint());

  // Normal signs per (crossing, label): walk each ribbon keeping d2 continuous.
  std::vector<std::array<double, 2>> nsign(crs.size(), {{0.0, 0.0}});
  for (const auto& rb : m_network.ribbons()) {
    double prevSign = 1;
    Eigen::Vector3d prevN = Eigen::Vector3d::Zero();
    bool havePrev = false;
    auto visit = [&](int c, int label) {
      if (c < 0) return;
      const Eigen::Vector3d nc = crs[c].normal.normalized();
      double sgn = 1;
      if (havePrev) sgn = prevSign * (prevN.dot(nc) >= 0 ? 1.0 : -1.0);
      if (nsign[c][label] == 0) nsign[c][label] = sgn;
      prevSign = nsign[c][label];
      prevN = nc;
      havePrev = true;
    };
    for (int s : rb.segments) {
      visit(segs[s].startCrossing, segs[s].startLabel);
      visit(segs[s].endCrossing, segs[s].endLabel);
    }
  }

  // Joints: frame and initial DoFs.
  std::vector<std::array<double, 2>> jlen(crs.size(), {{0.0, 0.0}});
  for (size_t c = 0; c < crs.size(); ++c) {
    for (int X = 0; X < 2; ++X) {
      double best = std::numeric_limits<double>::infinity();
      for (int s : {crs[c].incoming[X], crs[c].outgoing[X]}) {
        if (s < 0) continue;
        best = std::min(best, (nodes[segs[s].endNode] - nodes[segs[s].startNode]).norm() / (n - 1));
      }
      jlen[c][X] = best;
    }
    for (int X = 0; X < 2; ++X)
      if (!std::isfinite(jlen[c][X])) jlen[c][X] = jlen[c][1 - X];
  }
  m_nx = 0;
  for (size_t s = 0; s < segs.size(); ++s) {
    Segment& sg = m_segs[s];
    const auto& rs = segs[s];
    sg.pos.resize(n + 1);
    sg.theta.assign(n, 0.0);
    sg.srcT.resize(n);
    sg.srcR.resize(n);
    sg.srcTwist.assign(n + 1, 0.0);
    sg.restLen.assign(n, 0.0);
    sg.restKappa.assign(n + 1, 0.0);
    sg.width.assign(n, m_material.width);
    sg.rho.assign(n, 1.0);
    const Eigen::Vector3d P0 = nodes[rs.startNode], P1 = nodes[rs.endNode];
    sg.initialL = (P1 - P0).norm();
    for (int i = 0; i <= n; ++i) {
      const double a = (i - 0.5) / (n - 1);
      sg.pos[i] = (1 - a) * P0 + a * P1;
    }
    const int cr[2] = {rs.startCrossing, rs.endCrossing};
    const int lb[2] = {rs.startLabel, rs.endLabel};
    for (int e = 0; e < 2; ++e) {
      SegEnd& se = sg.end[e];
      se.crossing = cr[e];
      se.label = lb[e];
      se.edge = e == 0 ? 0 : n - 1;
      if (se.crossing >= 0) {
        se.offset = crs[se.crossing].offsetSign(se.label) * 0.5 * m_material.thickness;
        se.normalSign = nsign[se.crossing][se.label] == 0 ? 1.0 : nsign[se.crossing][se.label];
        const auto& C = crs[se.crossing];
        if (C.incoming[se.label] >= 0 && C.outgoing[se.label] >= 0) sg.rho[se.edge] = 0.5;
      }
    }
    // DoF layout: free vertices, then free thetas
    sg.vdof.assign(n + 1, -1);
    sg.tdof.assign(n, -1);
    auto vertexFree = [&](int v) {
      if (sg.end[0].crossing >= 0 && v <= 1) return false;
      if (sg.end[1].crossing >= 0 && v >= n - 1) return false;
      return true;
    };
    for (int v = 0; v <= n; ++v)
      if (vertexFree(v)) {
        sg.vdof[v] = m_nx;
        m_nx += 3;
      }
    for (int j = 0; j < n; ++j) {
      const bool driven = (j == 0 && sg.end[0].crossing >= 0) || (j == n - 1 && sg.end[1].crossing >= 0);
      if (!driven) sg.tdof[j] = m_nx++;
    }
    updateStiffness(int(s));
  }
  m_jointOffset = m_nx;
  m_nx += 9 * int(crs.size());
  m_x = Eigen::VectorXd::Zero(m_nx);
  for (size_t c = 0; c < crs.size(); ++c) {
    const Eigen::Vector3d nrm = crs[c].normal.normalized();
    auto proj = [&](const Eigen::Vector3d& t) {
      Eigen::Vector3d p = t - t.dot(nrm) * nrm;
      if (p.norm() < 1e-12) p = anyPerpendicular(nrm);
      return Eigen::Vector3d(p.normalized());
    };
    const Eigen::Vector3d tA = proj(crs[c].tangent[0]), tB = proj(crs[c].tangent[1]);
    const double alpha = std::atan2(tA.cross(tB).dot(nrm), tA.dot(tB));
    Joint& jt = m_joints[c];
    jt.ns = nrm;
    jt.bs = (std::cos(alpha / 2) * tA + std::sin(alpha / 2) * nrm.cross(tA)).normalized();
    jt.target = crs[c].position;
    const int o = m_jointOffset + 9 * int(c);
    m_x.segment<3>(o) = crs[c].position;
    m_x[o + 6] = alpha;
    m_x[o + 7] = jlen[c][0];
    m_x[o + 8] = jlen[c][1];
  }
  // Terminal vertex positions from the joints (need no frames), then frames.
  for (auto& sg : m_segs)
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      JointEndConst jc{m_joints[se.crossing].bs, m_joints[se.crossing].ns, se.label, se.offset,
                       se.normalSign, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.0};
      const int o = m_jointOffset + 9 * se.crossing;
      V3<double> w(0.0, 0.0, 0.0), xa, xb;
      double th;
      jointMapT(jc, w, m_x[o + 6], m_x[o + 7 + se.label], xa, xb, th);
      const Eigen::Vector3d pos = m_x.segment<3>(o);
      const int a = se.edge;
      sg.pos[a] = pos + xa.val();
      sg.pos[a + 1] = pos + xb.val();
    }
  for (auto& sg : m_segs) {
    for (int j = 0; j < n; ++j) sg.srcT[j] = (sg.pos[j + 1] - sg.pos[j]).normalized();
    Eigen::Vector3d r = anyPerpendicular(sg.srcT[0]);
    if (sg.end[0].crossing >= 0) {
      const Eigen::Vector3d d2 = sg.end[0].normalSign * m_joints[sg.end[0].crossing].ns;
      const Eigen::Vector3d c = d2.cross(sg.srcT[0]);
      if (c.norm() > 1e-9) r = c.normalized();
    }
    sg.srcR[0] = r;
    for (int j = 1; j < n; ++j) {
      Eigen::Vector3d rj = parallelTransport(sg.srcT[j - 1], sg.srcT[j], sg.srcR[j - 1]);
      rj = (rj - rj.dot(sg.srcT[j]) * sg.srcT[j]).normalized();
      sg.srcR[j] = rj;
    }
    for (int i = 1; i < n; ++i) {
      VertexFrames fr{sg.srcT[i - 1], sg.srcR[i - 1], sg.srcT[i], sg.srcR[i], 0.0};
      sg.srcTwist[i] = referenceTwist(sg.srcT[i - 1], sg.srcT[i], fr);
    }
    // terminal thetas (start first, the end's branch chosen nearest the start), min-twist interior
    double th0 = 0, th1 = 0;
    bool has0 = false, has1 = false;
    for (int e = 0; e < 2; ++e) {
      SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      double cum = 0;
      for (int i = 1; i < n; ++i) cum += sg.srcTwist[i];
      se.sourceTheta = e == 0 ? 0.0 : (has0 ? th0 - cum : 0.0);
      JointEndConst jc{m_joints[se.crossing].bs, m_joints[se.crossing].ns, se.label, se.offset,
                       se.normalSign, sg.srcT[se.edge], sg.srcR[se.edge], se.sourceTheta};
      const int o = m_jointOffset + 9 * se.crossing;
      V3<double> w(0.0, 0.0, 0.0), xa, xb;
      double th;
      jointMapT(jc, w, m_x[o + 6], m_x[o + 7 + se.label], xa, xb, th);
      se.sourceTheta = th;
      if (e == 0) {
        th0 = th;
        has0 = true;
      } else {
        th1 = th;
        has1 = true;
      }
    }
    if (has0 && !has1) th1 = th0;
    if (has1 && !has0) th0 = th1;
    // theta_j + sum of reference twists up to j interpolates linearly between the ends
    double cum = 0;
    std::vector<double> cumTw(n, 0.0);
    for (int j = 1; j < n; ++j) {
      cum += sg.srcTwist[j];
      cumTw[j] = cum;
    }
    const double total = th1 - th0 + cumTw[n - 1];
    for (int j = 0; j < n; ++j) sg.theta[j] = th0 - cumTw[j] + total * double(j) / double(n - 1);
  }
  // free DoFs from the state
  for (auto& sg : m_segs) {
    for (int v = 0; v <= n; ++v)
      if (sg.vdof[v] >= 0) m_x.segment<3>(sg.vdof[v]) = sg.pos[v];
    for (int j = 0; j < n; ++j)
      if (sg.tdof[j] >= 0) m_x[sg.tdof[j]] = sg.theta[j];
  }
  // design: zero rest curvature, node-distance segment rest lengths
  buildRestLengthMap();
  const int S = int(m_segs.size());
  m_np = n * S;
  m_p = Eigen::VectorXd::Zero(m_np);
  for (int s = 0; s < S; ++s) m_p[(n - 1) * S + s] = m_segs[s].initialL;
  applyDesign();
  m_initMinRestLen = std::numeric_limits<double>::infinity();
  for (const auto& sg : m_segs)
    for (double l : sg.restLen) m_initMinRestLen = std::min(m_initMinRestLen, l);
  setDoFs(m_x);
  // l0: bounding box of all rod vertices
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& sg : m_segs)
    for (const auto& p : sg.pos) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  m_l0 = (hi - lo).norm();
  for (int s = 0; s < S; ++s)
    for (int v = 0; v <= n; ++v)
      if (m_segs[s].vdof[v] >= 0) m_samples.emplace_back(s, v);
  setAttraction(m_att);
}

void WeaveModel::buildRestLengthMap() {
  const int n = m_n;
  const auto& crs = m_network.crossings();
  for (size_t s = 0; s < m_segs.size(); ++s) {
    Segment& sg = m_segs[s];
    sg.restLenMap.assign(n, {});
    std::vector<std::pair<int, double>> jointEdge[2];
    int nj = 0;
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      ++nj;
      int ctrl = -1;
      double best = std::numeric_limits<double>::infinity();
      for (int o : {crs[se.crossing].incoming[se.label], crs[se.crossing].outgoing[se.label]}) {
        if (o < 0) continue;
        if (m_segs[o].initialL < best) {
          best = m_segs[o].initialL;
          ctrl = o;
        }
      }
      if (ctrl < 0) ctrl = int(s);
      jointEdge[e] = {{ctrl, 1.0 / (n - 1)}};
      sg.restLenMap[se.edge] = jointEdge[e];
    }
    const double nfi = (n - 1) - 0.5 * nj;
    std::vector<std::pair<int, double>> freeMap{{int(s), 1.0 / nfi}};
    for (int e = 0; e < 2; ++e)
      for (auto [c, w] : jointEdge[e]) {
        bool merged = false;
        for (auto& fm : freeMap)
          if (fm.first == c) {
            fm.second -= 0.5 * w / nfi;
            merged = true;
          }
        if (!merged) freeMap.emplace_back(c, -0.5 * w / nfi);
      }
    for (int j = 0; j < n; ++j) {
      const bool jointEdgeJ = (j == 0 && sg.end[0].crossing >= 0) || (j == n - 1 && sg.end[1].crossing >= 0);
      if (!jointEdgeJ) sg.restLenMap[j] = freeMap;
    }
  }
}

}  // namespace weft::sim
