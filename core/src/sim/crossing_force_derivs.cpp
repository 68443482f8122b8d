// Derivatives of the crossing forces of a WeaveModel, for the stage-III contact objective of
// Ren, Panetta et al. 2021 (reference-notes §8.1-§8.2; the authors' rivetForces with skipBRods
// and the masked Hessian-vector product of ContactForceObjective's gradient).
//
// For crossing J and label X, G_J = dE_X/dq_J = sum over the segment ends e labelled X at J of
// J_e^T dE_s/dy_e, with y_e = [x_a, x_b, theta] the terminal-edge outputs of e's joint map
// (J_e = dy_e/dq_J, 7 x 9) and E_s the segment's elastic energy. Its derivative along the weights
// w_J, d/dz (w_J . G_J), is for each such end
//   (d/dz dE_s/dy_e) . (J_e w_J)  +  sum_k (dE_s/dy_e)_k (H_e[k] w_J)          (H_e[k] = d2 y_k/dq^2)
// where the first part is the segment's stencil Hessians applied to the local direction
// u = J_e w_J (placed on the driven local variables of end e only) and scattered back through the
// local-to-global maps: direct x entries, the joint maps of either end, the rest-length map onto
// the per-segment lengths L and the rest curvatures. Only the stencils touching the driven
// vertices a, a+1 and angle a of end e contribute (edges a-1..a+1, vertices a-1..a+2).
// Units: those of the energy (E x length^k); derivatives are exact for the current source frames.
#include <stdexcept>

#include "weft/sim/rod_stencils.hpp"
#include "weft/sim/weave_model.hpp"

namespace weft::sim {

std::vector<Eigen::Matrix<double, 9, 1>> WeaveModel::crossingGradients(int label) const {
  if (label != kLabelA && label != kLabelB) throw std::invalid_argument("crossingGradients: label must be A or B");
  std::vector<Eigen::Matrix<double, 9, 1>> out(numCrossings(), Eigen::Matrix<double, 9, 1>::Zero());
  for (int s = 0; s < numSegments(); ++s) {
    const Segment& sg = m_segs[s];
    if (!((sg.end[0].crossing >= 0 && sg.end[0].label == label) || (sg.end[1].crossing >= 0 && sg.end[1].label == label)))
      continue;
    Eigen::Matrix<double, 7, 1> g7[2];
    segmentEndGradients(s, g7);
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0 || se.label != label) continue;
      out[se.crossing] += jointMap(s, e).J.transpose() * g7[e];
    }
  }
  return out;
}

Eigen::Matrix3d WeaveModel::crossingNormalDerivative(int c) const {
  if (c < 0 || c >= numCrossings()) throw std::invalid_argument("crossingNormalDerivative: no such crossing");
  // x_a + x_b = 2 pos + 2 offset n for every end at c (offset = +-thickness/2 != 0)
  for (int s = 0; s < numSegments(); ++s)
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = m_segs[s].end[e];
      if (se.crossing != c || se.offset == 0) continue;
      const JointMapDerivs d = jointMap(s, e);
      return (d.J.block<3, 3>(0, 3) + d.J.block<3, 3>(3, 3)) / (2 * se.offset);
    }
  throw std::logic_error("crossingNormalDerivative: crossing has no segment end");
}

Eigen::VectorXd WeaveModel::crossingGradientsDerivative(int label,
                                                        const std::vector<Eigen::Matrix<double, 9, 1>>& w) const {
  if (label != kLabelA && label != kLabelB) throw std::invalid_argument("crossingGradientsDerivative: bad label");
  if (int(w.size()) != numCrossings()) throw std::invalid_argument("crossingGradientsDerivative: one weight per crossing");
  const int n = m_n, S = numSegments();
  Eigen::VectorXd out = Eigen::VectorXd::Zero(m_nx + m_np);
  const int lenBase = m_nx + (n - 1) * S;
  for (int s = 0; s < S; ++s) {
    const Segment& sg = m_segs[s];
    bool any = false;
    for (int e = 0; e < 2; ++e)
      any = any || (sg.end[e].crossing >= 0 && sg.end[e].label == label && !w[sg.end[e].crossing].isZero(0));
    if (!any) continue;
    JointMapDerivs jm[2];
    for (int e = 0; e < 2; ++e)
      if (sg.end[e].crossing >= 0) jm[e] = jointMap(s, e);
    // scatter of a local derivative r onto the globals
    auto scatterVertex = [&](int v, const Eigen::Vector3d& r) {
      if (sg.vdof[v] >= 0) {
        out.segment<3>(sg.vdof[v]) += r;
        return;
      }
      const int e = v <= 1 ? 0 : 1;
      const int o = crossingDofOffset(sg.end[e].crossing);
      const int k0 = v == sg.end[e].edge ? 0 : 3;
      out.segment<9>(o) += jm[e].J.block<3, 9>(k0, 0).transpose() * r;
    };
    auto scatterTheta = [&](int j, double r) {
      if (sg.tdof[j] >= 0) {
        out[sg.tdof[j]] += r;
        return;
      }
      const int e = j == 0 ? 0 : 1;
      out.segment<9>(crossingDofOffset(sg.end[e].crossing)) += r * jm[e].J.row(6).transpose();
    };
    auto scatterRestLen = [&](int j, double r) {
      for (auto [c, coef] : sg.restLenMap[j]) out[lenBase + c] += coef * r;
    };
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0 || se.label != label) continue;
      const Eigen::Matrix<double, 9, 1>& wJ = w[se.crossing];
      if (wJ.isZero(0)) continue;
      const Eigen::Matrix<double, 7, 1> u = jm[e].J * wJ;  // direction of [x_a, x_b, theta_a]
      const int a = se.edge;
      Eigen::Matrix<double, 7, 1> g7 = Eigen::Matrix<double, 7, 1>::Zero();
      auto dirVertex = [&](int v) -> Eigen::Vector3d {
        return (v == a || v == a + 1) ? Eigen::Vector3d(u.segment<3>(3 * (v - a))) : Eigen::Vector3d::Zero();
      };
      auto addG7Vertex = [&](int v, const double* gv) {
        if (v == a || v == a + 1) g7.segment<3>(3 * (v - a)) += Eigen::Vector3d(gv[0], gv[1], gv[2]);
      };
      for (int j = std::max(0, a - 1); j <= std::min(n - 1, a + 1); ++j) {
        Vec7 v, gl;
        Mat7 Hl;
        v << sg.pos[j], sg.pos[j + 1], sg.restLen[j];
        stretchEnergy(v, sg.stiff[j].stretch, sg.rho[j], gl, Hl);
        Vec7 d = Vec7::Zero();
        d.segment<3>(0) = dirVertex(j);
        d.segment<3>(3) = dirVertex(j + 1);
        const Vec7 r = Hl * d;
        scatterVertex(j, r.segment<3>(0));
        scatterVertex(j + 1, r.segment<3>(3));
        scatterRestLen(j, r[6]);
        addG7Vertex(j, &gl[0]);
        addG7Vertex(j + 1, &gl[3]);
      }
      for (int i = std::max(1, a - 1); i <= std::min(n - 1, a + 2); ++i) {
        Vec14 v, gl;
        Mat14 Hl;
        v << sg.pos[i - 1], sg.pos[i], sg.pos[i + 1], sg.theta[i - 1], sg.theta[i], sg.restLen[i - 1], sg.restLen[i],
            sg.restKappa[i];
        vertexEnergy(v, vertexFrames(sg, i), vertexStiffness(sg, i), gl, Hl);
        Vec14 d = Vec14::Zero();
        for (int k = 0; k < 3; ++k) d.segment<3>(3 * k) = dirVertex(i - 1 + k);
        if (i - 1 == a) d[9] = u[6];
        if (i == a) d[10] = u[6];
        const Vec14 r = Hl * d;
        for (int k = 0; k < 3; ++k) scatterVertex(i - 1 + k, r.segment<3>(3 * k));
        scatterTheta(i - 1, r[9]);
        scatterTheta(i, r[10]);
        scatterRestLen(i - 1, r[11]);
        scatterRestLen(i, r[12]);
        out[m_nx + restKappaIndex(s, i)] += r[13];
        for (int k = 0; k < 3; ++k) addG7Vertex(i - 1 + k, &gl[3 * k]);
        if (i - 1 == a) g7[6] += gl[9];
        if (i == a) g7[6] += gl[10];
      }
      // joint-map second derivatives
      Eigen::Matrix<double, 9, 1> hj = Eigen::Matrix<double, 9, 1>::Zero();
      for (int k = 0; k < 7; ++k) hj += g7[k] * (jm[e].H[k] * wJ);
      out.segment<9>(crossingDofOffset(se.crossing)) += hj;
    }
  }
  return out;
}

}  // namespace weft::sim
