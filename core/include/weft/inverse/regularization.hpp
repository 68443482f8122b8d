// Design regularisers of stages I and II (reference-notes.md §6, §7.1):
//   rest-length sum      R(p) = sum_s L_s                       (linear)
//   curvature smoothing  S(p) = 1/2 sum_pairs (kb_b - kb_a)^2   (1-D Laplacian of the rest
//     curvatures along each whole ribbon: consecutive rod vertices inside a segment, and across a
//     crossing where a ribbon continues, the last vertex of the incoming segment with the first of
//     the outgoing one); in the design objective of stages II and III scaled by (n / 20)^3 for n
//     edges per segment.
// The scale makes S a fixed discretisation of one functional, c * int (dk/ds)^2 ds over the
// ribbons' curvature density k: kb_i ~ k h (h = L / n), so the bare sum behaves as h^3 int k'^2
// and at 8 edges per segment weighed 15.6x more than at 20 against the (sample-normalised) target
// term; the coarse designs came out over-smoothed (regular_torus_1: sim_fit 0.0032 at resolution 8
// against 0.0025 at 20; 0.0026 with the scale, docs/inverse.md "Resolution-independent
// smoothing"). At 20 edges, the authors' resolution, the scale is 1 and the weights are theirs.
// Stage I keeps the bare sum: there the smoothing only conditions the joint x/p solve (weight
// 0.01); scaled, it left coarse stage-I solves nearly singular (the test cap at 6 edges stopped
// converging) and the final torus designs at 6 and 8 edges worse (0.0028, 0.0026 vs 0.0026, 0.0026).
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
  static constexpr int kReferenceResolution = 20;  // the resolution at which the weights are the authors'
  // resolutionIndependent: apply the (n/20)^3 scale (the design objective), else the bare sum (stage I)
  DesignRegularization(const sim::WeaveModel& model, bool resolutionIndependent);
  // (n / kReferenceResolution)^3 or 1: the factor applied to the bare sum of squared differences
  double resolutionScale() const { return m_scale; }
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
  double m_scale = 1;
  std::vector<std::pair<int, int>> m_pairs;
};

}  // namespace weft::inverse
