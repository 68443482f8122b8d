// Choosing the rod resolution (edges per segment) from a requested accuracy: model only what a
// scene needs.
//
// The discretisation error measured here is the chord sag of the rod polyline against a smooth
// ribbon centreline of the same curvature: an edge of length h on a curve of curvature kappa lies
// up to kappa h^2 / 8 away from the curve. A priori (before any solve) the ribbon curvature is
// estimated from the graph: each ribbon's polyline through its crossing nodes gives, at every
// interior node, the curvature of the circle through the node and its two neighbours; a segment
// takes the larger curvature of its two end nodes, and at resolution n its edges are L / n long.
// A posteriori the same sag is evaluated on a solved design's centrelines (per vertex
// kappa = 2 sin(psi / 2) / h_mean with psi the turning angle). Both are divided by the bounding-box
// diagonal of the nodes / centreline points, the normalisation of sim_fit, so an accuracy of 1e-3
// means "discretisation sag at most 0.1% of the model's diagonal". The error falls as 1 / n^2.
#pragma once
#include <vector>

#include "weft/design.hpp"
#include "weft/ribbon_network.hpp"

namespace weft {

// `weft design`'s default when neither --resolution nor --accuracy is given: a sag of 2.5e-4 of the
// diagonal, at most an eighth of the paper's sim_fit on every reference model (Table 1:
// 0.0021 - 0.0085). Measured with `weft bench tradeoff` (paper parameters, stages 1,2): sphere_1
// gets resolution 5, sim_fit equal to resolution 20's at 0.11 of its time; simple_hemoglobin_5_1
// gets 6, sim_fit 1.09 x resolution 20's at 0.18 of its time. The optimiser's own spread is of that
// order (sim_fit is not monotone in the resolution: 8 gave 1.11 x, 12 gave 1.05 x).
constexpr double kDefaultAccuracy = 2.5e-4;

// Predicted max chord sag / bbox diagonal of the network's rods at `resolution` edges per segment.
double predictedDiscretisationError(const RibbonNetwork& network, int resolution);

struct ResolutionChoice {
  int resolution = 20;
  double accuracy = 0;        // requested
  double predictedError = 0;  // predictedDiscretisationError at the chosen resolution
  bool met = false;           // predictedError <= accuracy (false: the upper limit was reached)
};
// The lowest resolution in [minResolution, maxResolution] whose predicted error is <= accuracy
// (maxResolution with met = false when none is). Throws std::invalid_argument if accuracy <= 0 or
// the range is empty / below 5.
ResolutionChoice chooseResolution(const RibbonNetwork& network, double accuracy, int minResolution = 5,
                                  int maxResolution = 40);

// Measured max chord sag / bbox diagonal of a design's deformed centrelines (0 for straight ones).
double designDiscretisationError(const Design& design);

}  // namespace weft
