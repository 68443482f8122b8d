// Moving a design (rest lengths and rest curvatures, reference-notes §2.3) between two
// resolutions of the same ribbon network: a design optimised with n edges per segment becomes the
// design of the same planar ribbons with m edges per segment. This is what lets a coarse design be
// checked in a fine simulation (`weft design --init coarse/design.json --resolution 20 --stages
// none`) or refined from a coarse start (coarse-to-fine).
//
// Per segment the rest length L_s (joint centre to joint centre) is resolution independent and is
// copied. The rest curvatures are integrated turning angles per vertex (kappaBar = 2 tan(phi/2));
// they are turned into a curvature density phi_i / (Voronoi length of vertex i), interpolated
// piecewise linearly (extended linearly past the end vertices) in the arclength from the
// segment's start (its joint centre, or its free end), and integrated back over the new vertices' Voronoi lengths; a last additive correction,
// distributed by Voronoi length, keeps each segment's total turning angle exactly, so the planar
// ribbon closes up and heads where it did. Smooth rest shapes are transferred to O(h^2); the
// simulation state x is not transferred (re-solve the equilibrium).
#pragma once
#include <Eigen/Core>

namespace weft::sim {

class WeaveModel;

// The design of `from` expressed at the resolution of `to` (same network, any two resolutions;
// equal resolutions return from.getDesign()). Throws std::invalid_argument if the networks'
// segment counts differ. Neither model is changed.
Eigen::VectorXd transferDesign(const WeaveModel& from, const WeaveModel& to);

}  // namespace weft::sim
