// Synthetic designs for the fab tests (built in code, mm per unit = 1 unless told): a circle
// ribbon with a constant turning angle, an S-curve, a long self-overlapping spiral, a straight
// ribbon longer than the bed, and a woven grid of ribbons with crossings.
#pragma once
#include <cmath>
#include <string>

#include "weft/design.hpp"

namespace weft::test {

inline DesignRibbon arcRibbon(int id, int edges, double edgeLength, double turn, double width, bool closed) {
  DesignRibbon r;
  r.id = id;
  r.label = "R" + std::to_string(id);
  r.closed = closed;
  r.restLengths.assign(edges, edgeLength);
  r.turningAngles.assign(edges, turn);
  if (!closed) r.turningAngles[0] = 0;
  r.widths.assign(edges, width);
  // A woven centerline is not needed by fab except for --size; give a plausible one.
  for (int k = 0; k <= edges; ++k) r.points.push_back(Eigen::Vector3d(k * edgeLength, 0, 0));
  return r;
}

// Closed circle of radius R (its vertices lie on a circle of radius l / (2 sin(pi/n))).
inline Design circleDesign(double R, int n, double width) {
  Design d;
  d.mmPerUnit = 1;
  double l = 2 * M_PI * R / n;
  d.ribbons.push_back(arcRibbon(1, n, l, 2 * M_PI / n, width, true));
  return d;
}

inline Design sCurveDesign() {
  Design d;
  DesignRibbon r = arcRibbon(1, 80, 5.0, 0.03, 12, false);
  for (int k = 40; k < 80; ++k) r.turningAngles[k] = -0.03;
  d.ribbons.push_back(r);
  return d;
}

// Constant curvature over 1.6 turns: the strip overlaps itself after one turn.
inline Design spiralDesign() {
  Design d;
  const int n = 200;
  const double turns = 1.6, R = 90;
  d.ribbons.push_back(arcRibbon(1, n, 2 * M_PI * R * turns / n, 2 * M_PI * turns / n, 15, false));
  return d;
}

inline Design longStraightDesign(double length = 2500, double width = 10) {
  Design d;
  const int n = 250;
  d.ribbons.push_back(arcRibbon(1, n, length / n, 0.0, width, false));
  // Small wiggle so it is not degenerate for hulls.
  for (int k = 1; k < n; ++k) d.ribbons[0].turningAngles[k] = 0.002 * std::sin(k * 0.1);
  return d;
}

// `count` open ribbons crossing each other every `pitch` mm (ids shared by the two ribbons that
// meet there), gently curved.
inline Design gridDesign(int count = 6, double length = 420, double pitch = 60, double width = 10) {
  Design d;
  const int per = 20;  // edges per pitch
  const int n = (int)std::round(length / pitch) * per;
  const double l = length / n;
  int crossingId = 0;
  for (int i = 0; i < count; ++i) {
    DesignRibbon r = arcRibbon(i + 1, n, l, 0.0, width, false);
    for (int k = 1; k < n; ++k) r.turningAngles[k] = 0.01 * std::sin(2 * M_PI * k / n + i);
    d.ribbons.push_back(r);
  }
  for (int i = 0; i < count; ++i)
    for (int c = 0; c + 1 < (int)std::round(length / pitch); ++c) {
      RibbonCrossingRef ref;
      ref.crossing = crossingId++;
      ref.arclength = (c + 1) * pitch;
      ref.edge = (c + 1) * per;
      ref.over = (c + i) % 2 == 0;
      d.ribbons[i].crossings.push_back(ref);
      DesignCrossing dc;
      dc.id = ref.crossing;
      dc.ribbonA = d.ribbons[i].id;
      dc.ribbonB = d.ribbons[(i + 1) % count].id;
      d.crossings.push_back(dc);
    }
  return d;
}

}  // namespace weft::test
