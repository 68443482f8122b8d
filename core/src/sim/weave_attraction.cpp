// The target attraction term of a WeaveModel (Ren, Panetta et al. 2021, reference-notes §1.3):
//   E_T = weight / l0^2 * 1/2 [ sum_J W_J |pos_J - xhat_J|^2 + sum_i Ws |x_i - P_i|^2 ]
// over the crossings J (targets xhat_J, the graph nodes) and the free centreline vertices x_i
// (closest target points P_i, frozen at setTarget() unless holdClosestPointsFixed is off, in
// which case the Hessian is the projection onto the normal space of P_i's feature). Its value,
// its weights and its contribution to the assembled gradient and Hessian. Conventions:
// weave_model.hpp.
#include <Eigen/Dense>
#include <set>
#include <stdexcept>

#include "sim/weave_assembly.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

namespace weft::sim {

double WeaveModel::attractionEnergy() const {
  if (m_att.weight == 0) return 0;
  double E = 0;
  for (int c = 0; c < numCrossings(); ++c)
    E += m_joints[c].weight * (m_x.segment<3>(crossingDofOffset(c)) - m_joints[c].target).squaredNorm();
  if (m_surface && m_sampleWeight > 0)
    for (size_t i = 0; i < m_samples.size(); ++i)
      E += m_sampleWeight * (m_segs[m_samples[i].first].pos[m_samples[i].second] - m_closest[i]).squaredNorm();
  return 0.5 * m_att.weight / (m_l0 * m_l0) * E;
}

void WeaveModel::setAttraction(const AttractionSettings& st) {
  m_att = st;
  computeSampleWeights();
}

void WeaveModel::setTarget(std::shared_ptr<const SurfaceQuery> surface, const AttractionSettings& st) {
  m_surface = std::move(surface);
  m_att = st;
  updateClosestPoints();
  computeSampleWeights();
}

void WeaveModel::setCrossingTargets(const std::vector<Eigen::Vector3d>& t) {
  if (int(t.size()) != numCrossings()) throw std::invalid_argument("setCrossingTargets: wrong size");
  for (int c = 0; c < numCrossings(); ++c) m_joints[c].target = t[c];
}

void WeaveModel::computeSampleWeights() {
  const auto& crs = m_network.crossings();
  std::set<int> features(m_att.featureCrossings.begin(), m_att.featureCrossings.end());
  const bool useFeatures = m_att.featureMultiplier != 1.0 || !features.empty();
  if (useFeatures)
    for (int c = 0; c < numCrossings(); ++c)
      if (crs[c].valence == 2) features.insert(c);
  double denom = 0;
  for (int c = 0; c < numCrossings(); ++c) denom += features.count(c) ? m_att.featureMultiplier : 1.0;
  const double jw = m_surface ? m_att.jointWeight : 1.0;
  for (int c = 0; c < numCrossings(); ++c)
    m_joints[c].weight = jw * (features.count(c) ? m_att.featureMultiplier : 1.0) / (3.0 * denom);
  m_sampleWeight = (m_surface && !m_samples.empty()) ? (1.0 - m_att.jointWeight) / (3.0 * m_samples.size()) : 0.0;
}

void WeaveModel::updateClosestPoints() {
  if (!m_surface) return;
  std::vector<Eigen::Vector3d> pts(m_samples.size());
  for (size_t i = 0; i < m_samples.size(); ++i) pts[i] = m_segs[m_samples[i].first].pos[m_samples[i].second];
  const auto cps = m_surface->closest(pts, m_threads);
  m_closest.resize(cps.size());
  m_closestInfo.resize(cps.size());
  for (size_t i = 0; i < cps.size(); ++i) {
    m_closest[i] = cps[i].point;
    m_closestInfo[i] = {cps[i].featureDim, cps[i].direction};
  }
}

// Added after the elastic terms (the same order of floating-point sums as before the split).
void WeaveModel::addAttractionDerivatives(const Assembly& as, Eigen::VectorXd& g, double* h) const {
  const bool wantH = h != nullptr;
  if (m_att.weight != 0) {
    const double sc = m_att.weight / (m_l0 * m_l0);
    for (int c = 0; c < numCrossings(); ++c) {
      const int o = crossingDofOffset(c);
      const double w = sc * m_joints[c].weight;
      g.segment<3>(o) += w * (m_x.segment<3>(o) - m_joints[c].target);
      if (wantH)
        for (int d = 0; d < 3; ++d) h[as.diagSlot[o + d]] += w;
    }
    if (m_surface && m_sampleWeight > 0) {
      const double w = sc * m_sampleWeight;
      for (size_t i = 0; i < m_samples.size(); ++i) {
        const int d = m_segs[m_samples[i].first].vdof[m_samples[i].second];
        g.segment<3>(d) += w * (m_segs[m_samples[i].first].pos[m_samples[i].second] - m_closest[i]);
        if (!wantH) continue;
        Eigen::Matrix3d Hs = w * Eigen::Matrix3d::Identity();
        if (!m_att.holdClosestPointsFixed) {
          const auto& ci = m_closestInfo[i];
          const Eigen::Vector3d u = ci.second;
          if (ci.first == 2) Hs = w * u * u.transpose();
          else if (ci.first == 1) Hs = w * (Eigen::Matrix3d::Identity() - u * u.transpose());
        }
        int k = 0;
        for (int a = 0; a < 3; ++a)
          for (int b = a; b < 3; ++b) h[as.sampleSlots[i][k++]] += Hs(a, b);
      }
    }
  }
}

}  // namespace weft::sim
