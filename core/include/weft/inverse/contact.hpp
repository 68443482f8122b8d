// The stage-III contact objective of Ren, Panetta et al. 2021 (reference-notes.md §8.2, the
// authors' ContactForceObjective): with f_J, tau_J the force and torque of the A ribbon at
// crossing J (WeaveModel::crossingGradients(A): f = -dE_A/dpos, tau = -dE_A/domega), n_J the
// crossing normal and f_n = s_J n_J . f_J the separation force (s_J = +1 for AOverB, else -1;
// > 0 = the ribbons pull apart),
//   C(x, p) = 1/2 sum_J [ w_n (f_n - eps)_+^2 + w_t (|f|^2 - f_n^2) + w_tau |tau|^2 ],
// with the boundary weights at crossings of valence < 4. Exact gradients:
//   dC/dz = -d/dz sum_J g_J . G_J   (WeaveModel::crossingGradientsDerivative, z = [x; p])
//           + sum_J (w_n (f_n - eps)_+ - w_t f_n) s_J f_J^T dn_J/domega   (on omega_J),
//   g_J = [w_n (f_n - eps)_+ s n + w_t (f - f_n s n) ; w_tau tau ; 0 0 0].
// eps may differ per crossing (ContactWeights::thresholds: stage III's augmented Lagrangian puts
// its multipliers there). normalForcePartials() gives df_n/d[x; p] of one crossing (the same
// formula with g_J = [s n; 0; 0], coefficient s), for the Gauss-Newton model of the normal term.
// The torque is the derivative in the model's rotation parametrisation: C equals the authors'
// value at omega = 0 (after updateSourceFrames(), as in the equilibrium solver and the adjoint).
// Units: force^2 (E x length^2 squared); weights dimensionless, eps a force.
#pragma once
#include <Eigen/Core>
#include <vector>

#include "weft/sim/weave_model.hpp"

namespace weft::inverse {

struct ContactWeights {
  double normal = 10, tangential = 1, torque = 0;                  // interior crossings (valence 4)
  double boundaryNormal = 0, boundaryTangential = 0, boundaryTorque = 0;  // valence < 4
  double threshold = 0;  // eps: normal forces above it are penalised
  std::vector<double> thresholds;  // per crossing; overrides `threshold` when non-empty
  double thresholdAt(int c) const { return thresholds.empty() ? threshold : thresholds[c]; }
};

// One active normal term of C: crossing c with f_n > eps_c and weight w_n > 0.
struct ActiveNormalTerm {
  int crossing = -1;
  double weight = 0;  // w_n (unscaled by the objective's contact weight)
};

class ContactObjective {
 public:
  ContactObjective(const sim::WeaveModel& model, const ContactWeights& weights);
  // C at the model's current (x, p); gradients w.r.t. x and p if non-null.
  double evaluate(const sim::WeaveModel& model, Eigen::VectorXd* gx, Eigen::VectorXd* gp) const;
  const ContactWeights& weights() const { return m_w; }
  // The crossings whose normal term is active at the model's state (f_n > eps, w_n > 0).
  std::vector<ActiveNormalTerm> activeNormalTerms(const sim::WeaveModel& model) const;

 private:
  ContactWeights m_w;
  std::vector<char> m_boundary;  // per crossing: valence < 4
};

// Partial derivatives of the listed crossings' separation forces f_n = s n . f with respect to
// z = [x; p] (numSimDofs + numDesignDofs values each) at the model's current state and source
// frames (exact; ContactObjective's gradient is sum_J w_n (f_n - eps)_+ times these for the
// normal part).
std::vector<Eigen::VectorXd> normalForcePartials(const sim::WeaveModel& model, const std::vector<int>& crossings);

// Threshold of the authors' driver (reference-notes §8.3): the 75th percentile of the separation
// forces with the boundary crossings' set to 0, clamped to <= 0 (the intent of their
// np.min(percentile, 0), which as written drops the clamp).
double contactThreshold(const std::vector<double>& normalForces);

}  // namespace weft::inverse
