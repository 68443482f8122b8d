// The stage-III contact objective and its exact gradient (see weft/inverse/contact.hpp).
#include "weft/inverse/contact.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace weft::inverse {

ContactObjective::ContactObjective(const sim::WeaveModel& model, const ContactWeights& w) : m_w(w) {
  const auto& crs = model.network().crossings();
  if (!m_w.thresholds.empty() && m_w.thresholds.size() != crs.size())
    throw std::invalid_argument("ContactObjective: one threshold per crossing");
  m_boundary.resize(crs.size());
  for (size_t c = 0; c < crs.size(); ++c) m_boundary[c] = crs[c].valence < 4;
}

double ContactObjective::evaluate(const sim::WeaveModel& model, Eigen::VectorXd* gx, Eigen::VectorXd* gp) const {
  const int J = model.numCrossings();
  const auto G = model.crossingGradients(kLabelA);
  const auto& crs = model.network().crossings();
  std::vector<Eigen::Matrix<double, 9, 1>> g(J, Eigen::Matrix<double, 9, 1>::Zero());
  std::vector<double> normalCoef(J, 0.0);  // (w_n (f_n - eps)_+ - w_t f_n) s
  double C = 0;
  bool anyWeight = false;
  for (int c = 0; c < J; ++c) {
    const bool b = m_boundary[c];
    const double wn = b ? m_w.boundaryNormal : m_w.normal;
    const double wt = b ? m_w.boundaryTangential : m_w.tangential;
    const double wr = b ? m_w.boundaryTorque : m_w.torque;
    if (wn == 0 && wt == 0 && wr == 0) continue;
    const Eigen::Vector3d f = -G[c].head<3>(), tau = -G[c].segment<3>(3);
    const Eigen::Vector3d n = model.crossingNormal(c);
    const double s = crs[c].type == CrossingType::AOverB ? 1.0 : -1.0;
    const double fn = s * n.dot(f);
    const double act = std::max(fn - m_w.thresholdAt(c), 0.0);
    C += 0.5 * (wn * act * act + wt * (f.squaredNorm() - fn * fn) + wr * tau.squaredNorm());
    g[c].head<3>() = wn * act * s * n + wt * (f - fn * s * n);
    g[c].segment<3>(3) = wr * tau;
    normalCoef[c] = (wn * act - wt * fn) * s;
    anyWeight = anyWeight || !g[c].isZero(0) || normalCoef[c] != 0;
  }
  if (gx || gp) {
    const int nx = model.numSimDofs(), np = model.numDesignDofs();
    Eigen::VectorXd d = anyWeight ? Eigen::VectorXd(-model.crossingGradientsDerivative(kLabelA, g))
                                  : Eigen::VectorXd(Eigen::VectorXd::Zero(nx + np));
    for (int c = 0; c < J; ++c) {
      if (normalCoef[c] == 0) continue;
      const Eigen::Vector3d f = -G[c].head<3>();
      d.segment<3>(model.crossingDofOffset(c) + 3) += normalCoef[c] * model.crossingNormalDerivative(c).transpose() * f;
    }
    if (gx) *gx = d.head(nx);
    if (gp) *gp = d.tail(np);
  }
  return C;
}

std::vector<ActiveNormalTerm> ContactObjective::activeNormalTerms(const sim::WeaveModel& model) const {
  std::vector<ActiveNormalTerm> out;
  const auto G = model.crossingGradients(kLabelA);
  const auto& crs = model.network().crossings();
  for (int c = 0; c < model.numCrossings(); ++c) {
    const double wn = m_boundary[c] ? m_w.boundaryNormal : m_w.normal;
    if (wn == 0) continue;
    const double s = crs[c].type == CrossingType::AOverB ? 1.0 : -1.0;
    const double fn = -s * model.crossingNormal(c).dot(G[c].head<3>());
    if (fn > m_w.thresholdAt(c)) out.push_back({c, wn});
  }
  return out;
}

std::vector<Eigen::VectorXd> normalForcePartials(const sim::WeaveModel& model, const std::vector<int>& crossings) {
  const int J = model.numCrossings();
  const auto& crs = model.network().crossings();
  const auto G = model.crossingGradients(kLabelA);
  std::vector<Eigen::VectorXd> out;
  out.reserve(crossings.size());
  std::vector<Eigen::Matrix<double, 9, 1>> g(J, Eigen::Matrix<double, 9, 1>::Zero());
  for (int c : crossings) {
    const double s = crs[c].type == CrossingType::AOverB ? 1.0 : -1.0;
    g[c].head<3>() = s * model.crossingNormal(c);
    Eigen::VectorXd d = -model.crossingGradientsDerivative(kLabelA, g);
    g[c].setZero();
    const Eigen::Vector3d f = -G[c].head<3>();
    d.segment<3>(model.crossingDofOffset(c) + 3) += s * model.crossingNormalDerivative(c).transpose() * f;
    out.push_back(std::move(d));
  }
  return out;
}

double contactThreshold(const std::vector<double>& fn) {
  if (fn.empty()) return 0;
  std::vector<double> v = fn;
  std::sort(v.begin(), v.end());
  const double pos = 0.75 * double(v.size() - 1);  // numpy's default (linear) percentile
  const size_t lo = size_t(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  const double p75 = v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
  return std::min(p75, 0.0);
}

}  // namespace weft::inverse
