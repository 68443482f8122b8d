// Design transfer between resolutions (see weft/sim/design_transfer.hpp).
#include "weft/sim/design_transfer.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "weft/sim/weave_model.hpp"

namespace weft::sim {
namespace {

// Arclength of rod vertex i from the segment's start: its joint centre (the middle of terminal
// edge 0) when the start is a crossing, else the free end vertex 0.
std::vector<double> vertexArclengths(const std::vector<double>& edgeLengths, bool startAtJoint) {
  std::vector<double> u(edgeLengths.size() + 1, 0.0);
  for (size_t j = 0; j < edgeLengths.size(); ++j) u[j + 1] = u[j] + edgeLengths[j];
  if (startAtJoint)
    for (double& v : u) v -= 0.5 * edgeLengths[0];
  return u;
}

}  // namespace

Eigen::VectorXd transferDesign(const WeaveModel& from, const WeaveModel& to) {
  if (from.numSegments() != to.numSegments())
    throw std::invalid_argument("transferDesign: the models have different networks");
  if (from.resolution() == to.resolution()) return from.getDesign();
  const int S = from.numSegments(), n = from.resolution(), m = to.resolution();
  const Eigen::VectorXd& pf = from.getDesign();
  // rest lengths first (the new per-edge lengths follow from them), curvatures zero for now
  Eigen::VectorXd pt = Eigen::VectorXd::Zero(to.numDesignDofs());
  for (int s = 0; s < S; ++s) pt[to.restLengthIndex(s)] = pf[from.restLengthIndex(s)];
  WeaveModel fine(to);
  fine.setDesign(pt);
  for (int s = 0; s < S; ++s) {
    const bool startJoint = from.segmentEndIsJoint(s, 0);
    const std::vector<double> lf = from.segmentRestLengths(s), lt = fine.segmentRestLengths(s);
    const std::vector<double> uf = vertexArclengths(lf, startJoint), ut = vertexArclengths(lt, startJoint);
    // curvature density at the old interior vertices 1..n-1
    std::vector<double> dens(n + 1, 0.0);
    double totalTurn = 0;
    for (int i = 1; i < n; ++i) {
      const double phi = 2 * std::atan(0.5 * pf[from.restKappaIndex(s, i)]);
      totalTurn += phi;
      dens[i] = phi / (0.5 * (lf[i - 1] + lf[i]));
    }
    std::vector<double> phiNew(m + 1, 0.0), vor(m + 1, 0.0);
    double newTurn = 0, vorSum = 0;
    int k = 1;  // old interval [uf[k], uf[k+1]] holding the new vertex
    for (int j = 1; j < m; ++j) {
      const double u = ut[j];
      // piecewise linear inside, extended linearly beyond the first and last old vertices
      // (second order there too; n >= 5 gives at least 4 interior vertices)
      while (k + 1 < n - 1 && uf[k + 1] < u) ++k;
      const double t = (u - uf[k]) / std::max(uf[k + 1] - uf[k], 1e-300);
      const double d = (1 - t) * dens[k] + t * dens[k + 1];
      vor[j] = 0.5 * (lt[j - 1] + lt[j]);
      phiNew[j] = d * vor[j];
      newTurn += phiNew[j];
      vorSum += vor[j];
    }
    // keep the segment's total turning angle exactly
    const double corr = vorSum > 0 ? (totalTurn - newTurn) / vorSum : 0.0;
    for (int j = 1; j < m; ++j) pt[to.restKappaIndex(s, j)] = 2 * std::tan(0.5 * (phiNew[j] + corr * vor[j]));
  }
  return pt;
}

}  // namespace weft::sim
