// Design regularisers of stages I and II (reference-notes.md §6, §7.1):
//   rest-length sum      R(p) = sum_s L_s                       (linear)
//   curvature smoothing  S(p) = 1/2 sum_pairs (kb_b - kb_a)^2   (1-D Laplacian of the rest
//     curvatures along each whole ribbon: consecutive rod vertices inside a segment, and across a
//     crossing where a ribbon continues, the last vertex of the incoming segment with the first of
//     the outgoing one)
// Design vector layout: that of sim::WeaveModel (rest curvatures, then one rest length per segment).
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <utility>
#include <vector>

#include "weft/sim/weave_model.hpp"

namespace weft::inverse {

class DesignRegularization {
 public:
  explicit DesignRegularization(const sim::WeaveModel& model);
  int numDesignDofs() const { return m_np; }
  // Pairs (a, b) of design indices whose rest curvatures are smoothed.
  const std::vector<std::pair<int, int>>& smoothingPairs() const { return m_pairs; }
  double restLengthSum(const Eigen::VectorXd& p) const;
  void restLengthSumGradient(Eigen::VectorXd& g, double weight) const;  // g += weight dR/dp
  double smoothing(const Eigen::VectorXd& p) const;
  void smoothingGradient(const Eigen::VectorXd& p, Eigen::VectorXd& g, double weight) const;  // g += w dS/dp
  // Upper-triangle triplets of weight * d2S/dp2, with indices shifted by `offset`.
  void smoothingHessianTriplets(std::vector<Eigen::Triplet<double>>& out, double weight, int offset) const;

 private:
  int m_np = 0;
  int m_firstLength = 0, m_numSegments = 0;
  std::vector<std::pair<int, int>> m_pairs;
};

}  // namespace weft::inverse
