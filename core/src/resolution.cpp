// Rod resolution from a requested accuracy (see weft/resolution.hpp for the error model).
#include "weft/resolution.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace weft {
namespace {

// Curvature of the circle through a, b, c (0 if collinear or degenerate).
double circleCurvature(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d u = b - a, v = c - b, w = c - a;
  const double lu = u.norm(), lv = v.norm(), lw = w.norm();
  if (lu <= 0 || lv <= 0 || lw <= 0) return 0;
  // kappa = 2 sin(angle at b between the chords) / |c - a| = 2 |u x v| / (|u| |v| |w|)
  return 2.0 * u.cross(v).norm() / (lu * lv * lw);
}

double bboxDiagonal(const std::vector<Eigen::Vector3d>& pts) {
  if (pts.empty()) return 1;
  Eigen::Vector3d lo = pts[0], hi = pts[0];
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double d = (hi - lo).norm();
  return d > 0 ? d : 1;
}

}  // namespace

double predictedDiscretisationError(const RibbonNetwork& net, int resolution) {
  if (resolution < 1) throw std::invalid_argument("resolution must be positive");
  const auto& V = net.graph().nodes;
  std::vector<Eigen::Vector3d> pts(V.begin(), V.end());
  const double diag = bboxDiagonal(pts);
  const auto& segs = net.segments();
  // Node curvature along each ribbon; a node met twice (a self-crossing ribbon) keeps the larger.
  std::vector<double> segKappa(segs.size(), 0.0);
  for (const auto& rib : net.ribbons()) {
    const int m = (int)rib.segments.size();
    for (int k = 0; k < m; ++k) {
      // node between segment k and k+1 (wrapping on closed ribbons)
      if (k + 1 >= m && !rib.closed) break;
      const RibbonSegment& s0 = segs[rib.segments[k]];
      const RibbonSegment& s1 = segs[rib.segments[(k + 1) % m]];
      const double kappa = circleCurvature(V[s0.startNode], V[s0.endNode], V[s1.endNode]);
      segKappa[rib.segments[k]] = std::max(segKappa[rib.segments[k]], kappa);
      segKappa[rib.segments[(k + 1) % m]] = std::max(segKappa[rib.segments[(k + 1) % m]], kappa);
    }
  }
  double worst = 0;
  for (size_t s = 0; s < segs.size(); ++s) {
    const double L = (V[segs[s].endNode] - V[segs[s].startNode]).norm();
    const double h = L / resolution;
    worst = std::max(worst, segKappa[s] * h * h / 8.0);
  }
  return worst / diag;
}

ResolutionChoice chooseResolution(const RibbonNetwork& net, double accuracy, int minResolution, int maxResolution) {
  if (!(accuracy > 0)) throw std::invalid_argument("accuracy must be positive");
  if (minResolution < 5 || maxResolution < minResolution) throw std::invalid_argument("bad resolution range");
  ResolutionChoice c;
  c.accuracy = accuracy;
  for (int n = minResolution; n <= maxResolution; ++n) {
    c.resolution = n;
    c.predictedError = predictedDiscretisationError(net, n);
    if (c.predictedError <= accuracy) {
      c.met = true;
      return c;
    }
  }
  return c;
}

double designDiscretisationError(const Design& design) {
  std::vector<Eigen::Vector3d> all;
  for (const auto& r : design.ribbons) all.insert(all.end(), r.points.begin(), r.points.end());
  const double diag = bboxDiagonal(all);
  double worst = 0;
  for (const auto& r : design.ribbons) {
    const auto& P = r.points;
    for (size_t i = 1; i + 1 < P.size(); ++i) {
      const double a = (P[i] - P[i - 1]).norm(), b = (P[i + 1] - P[i]).norm();
      const double kappa = circleCurvature(P[i - 1], P[i], P[i + 1]);
      const double h = std::max(a, b);
      worst = std::max(worst, kappa * h * h / 8.0);
    }
  }
  return worst / diag;
}

}  // namespace weft
