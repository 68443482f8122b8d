// Design regularisers (see weft/inverse/regularization.hpp).
#include "weft/inverse/regularization.hpp"

#include <cmath>

namespace weft::inverse {

DesignRegularization::DesignRegularization(const sim::WeaveModel& model, bool resolutionIndependent) {
  m_np = model.numDesignDofs();
  m_numSegments = model.numSegments();
  m_firstLength = model.restLengthIndex(0);
  const int n = model.resolution();
  if (resolutionIndependent) m_scale = std::pow(double(n) / kReferenceResolution, 3);
  for (int s = 0; s < m_numSegments; ++s)
    for (int i = 1; i + 1 <= n - 1; ++i) m_pairs.push_back({model.restKappaIndex(s, i), model.restKappaIndex(s, i + 1)});
  const auto& net = model.network();
  for (const auto& c : net.crossings())
    for (int X = 0; X < 2; ++X)
      if (c.incoming[X] >= 0 && c.outgoing[X] >= 0)
        m_pairs.push_back({model.restKappaIndex(c.incoming[X], n - 1), model.restKappaIndex(c.outgoing[X], 1)});
}

double DesignRegularization::restLengthSum(const Eigen::VectorXd& p) const {
  return p.segment(m_firstLength, m_numSegments).sum();
}

void DesignRegularization::restLengthSumGradient(Eigen::VectorXd& g, double weight) const {
  g.segment(m_firstLength, m_numSegments).array() += weight;
}

double DesignRegularization::smoothing(const Eigen::VectorXd& p) const {
  double s = 0;
  for (auto& [a, b] : m_pairs) s += 0.5 * (p[b] - p[a]) * (p[b] - p[a]);
  return m_scale * s;
}

void DesignRegularization::smoothingGradient(const Eigen::VectorXd& p, Eigen::VectorXd& g, double w) const {
  for (auto& [a, b] : m_pairs) {
    double d = w * m_scale * (p[b] - p[a]);
    g[b] += d;
    g[a] -= d;
  }
}

void DesignRegularization::smoothingHessianTriplets(std::vector<Eigen::Triplet<double>>& out, double w,
                                                    int offset) const {
  w *= m_scale;
  for (auto& [a, b] : m_pairs) {
    out.emplace_back(offset + a, offset + a, w);
    out.emplace_back(offset + b, offset + b, w);
    out.emplace_back(offset + std::min(a, b), offset + std::max(a, b), -w);
  }
}

}  // namespace weft::inverse
