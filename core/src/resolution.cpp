// Rod resolution from a requested accuracy (see weft/resolution.hpp for the error model).
#include "weft/resolution.hpp"

#include <Eigen/Eigenvalues>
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

PredictedError predictDiscretisationError(const RibbonNetwork& net, int resolution, double ribbonWidth) {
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
  PredictedError e;
  for (size_t s = 0; s < segs.size(); ++s) {
    const double L = (V[segs[s].endNode] - V[segs[s].startNode]).norm();
    const double h = L / resolution;
    e.sag = std::max(e.sag, segKappa[s] * h * h / 8.0);
  }
  e.sag /= diag;
  if (ribbonWidth > 0) {
    // Surface normal at every node of valence >= 3: the direction least spanned by its unit edges.
    const auto& E = net.graph().edges;
    std::vector<Eigen::Matrix3d> spread(V.size(), Eigen::Matrix3d::Zero());
    std::vector<int> valence(V.size(), 0);
    for (const auto& ed : E) {
      const Eigen::Vector3d d = V[ed[1]] - V[ed[0]];
      const double l = d.norm();
      if (!(l > 0)) continue;
      const Eigen::Vector3d u = d / l;
      for (int k = 0; k < 2; ++k) {
        spread[ed[k]] += u * u.transpose();
        ++valence[ed[k]];
      }
    }
    std::vector<Eigen::Vector3d> normal(V.size(), Eigen::Vector3d::Zero());
    for (size_t i = 0; i < V.size(); ++i) {
      if (valence[i] < 3) continue;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(spread[i]);
      normal[i] = es.eigenvectors().col(0);  // eigenvalues ascending
    }
    // Geodesic torsion along each segment: the turn of the normal about the chord, tau_g L ~
    // (n1 - n0) . (n_mid x t); a rod edge of length h leaves a width corner (w/2) tau_g h off.
    double worst = 0;
    for (const auto& seg : segs) {
      const Eigen::Vector3d& n0 = normal[seg.startNode];
      Eigen::Vector3d n1 = normal[seg.endNode];
      if (n0.squaredNorm() == 0 || n1.squaredNorm() == 0) continue;
      if (n0.dot(n1) < 0) n1 = -n1;
      const Eigen::Vector3d chord = V[seg.endNode] - V[seg.startNode];
      const double L = chord.norm();
      const Eigen::Vector3d mid = (n0 + n1).normalized();
      if (!(L > 0) || !mid.allFinite()) continue;
      const Eigen::Vector3d b = mid.cross(chord / L);
      worst = std::max(worst, std::abs((n1 - n0).dot(b)));
    }
    e.twist = kTwistErrorCalibration * 0.5 * ribbonWidth * worst / resolution / diag;
  }
  return e;
}

double predictedDiscretisationError(const RibbonNetwork& net, int resolution, double ribbonWidth) {
  return predictDiscretisationError(net, resolution, ribbonWidth).total();
}

ResolutionChoice chooseResolution(const RibbonNetwork& net, double accuracy, int minResolution, int maxResolution,
                                  double ribbonWidth) {
  if (!(accuracy > 0)) throw std::invalid_argument("accuracy must be positive");
  if (minResolution < 5 || maxResolution < minResolution) throw std::invalid_argument("bad resolution range");
  ResolutionChoice c;
  c.accuracy = accuracy;
  for (int n = minResolution; n <= maxResolution; ++n) {
    c.resolution = n;
    const PredictedError e = predictDiscretisationError(net, n, ribbonWidth);
    c.predictedError = e.total();
    c.predictedSag = e.sag;
    c.predictedTwist = e.twist;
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
