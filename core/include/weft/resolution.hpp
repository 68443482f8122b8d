// Choosing the rod resolution (edges per segment) from a requested accuracy: model only what a
// scene needs.
//
// Two discretisation errors are predicted a priori (before any solve), both divided by the
// bounding-box diagonal of the graph's nodes, the normalisation of sim_fit:
// - sag: an edge of length h on a curve of curvature kappa lies up to kappa h^2 / 8 off the curve.
//   Each ribbon's polyline through its crossing nodes gives, at every interior node, the curvature
//   of the circle through the node and its two neighbours; a segment takes the larger curvature of
//   its two end nodes, and at resolution n its edges are L / n long. Falls as 1 / n^2.
// - twist: sim_fit measures the ribbon's width corners, and a ribbon running across the surface's
//   principal directions must twist with it (geodesic torsion tau_g); a rod of straight edges with
//   one material frame each follows that twist in steps, leaving the corners up to about
//   (w / 2) tau_g h off the surface. tau_g L is estimated per segment from the surface normals at its
//   end nodes (the direction least spanned by each node's edges): the turn of the normal about the
//   chord. Falls as 1 / n; zero along lines of curvature (a sphere, a torus' meridians/parallels).
//   The constant kTwistErrorCalibration is fitted to `weft bench tradeoff` sweeps (resolutions 5,
//   8, 12, 20; stages I-II with the resolution-independent smoothing of stage II):
//   sim_fit(n) - sim_fit(20) ~ C (1/n - 1/20) with C / (predicted C) = 0.53-0.70 on
//   simple_hemoglobin_5_1 (0.7 kept: the larger) and 0.10-0.12 on regular_torus_1 (the predictor is
//   conservative there), while sphere_1's sim_fit does not change with n. (Before the smoothing
//   was made resolution-independent, coarse designs were over-smoothed and the fit gave 1.5.)
// The total is their sum. A posteriori the sag is evaluated on a solved design's centrelines (per
// vertex kappa = 2 sin(psi / 2) / h_mean with psi the turning angle).
#pragma once
#include <vector>

#include "weft/design.hpp"
#include "weft/ribbon_network.hpp"

namespace weft {

// `weft design`'s default when neither --resolution nor --accuracy is given (see the README's
// trade-off section for what it gives on the reference models).
constexpr double kDefaultAccuracy = 5e-4;

// See the top of this file: twist ~ 0.7 x (w / 2) tau_g h.
constexpr double kTwistErrorCalibration = 0.7;

struct PredictedError {
  double sag = 0, twist = 0;  // fractions of the bbox diagonal
  double total() const { return sag + twist; }
};
// Predicted discretisation errors of the network's rods at `resolution` edges per segment for
// ribbons of width `ribbonWidth` (model units; the widest when the width varies; 0 = sag only).
PredictedError predictDiscretisationError(const RibbonNetwork& network, int resolution, double ribbonWidth);
double predictedDiscretisationError(const RibbonNetwork& network, int resolution, double ribbonWidth = 0);

struct ResolutionChoice {
  int resolution = 20;
  double accuracy = 0;        // requested
  double predictedError = 0;  // predictedDiscretisationError at the chosen resolution
  double predictedSag = 0, predictedTwist = 0;  // its two parts
  bool met = false;           // predictedError <= accuracy (false: the upper limit was reached)
};
// The lowest resolution in [minResolution, maxResolution] whose predicted error is <= accuracy
// (maxResolution with met = false when none is). Throws std::invalid_argument if accuracy <= 0 or
// the range is empty / below 5.
ResolutionChoice chooseResolution(const RibbonNetwork& network, double accuracy, int minResolution = 5,
                                  int maxResolution = 40, double ribbonWidth = 0);

// Measured max chord sag / bbox diagonal of a design's deformed centrelines (0 for straight ones).
double designDiscretisationError(const Design& design);

}  // namespace weft
