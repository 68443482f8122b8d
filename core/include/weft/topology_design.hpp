// The topology design: a Design made from the ribbon network alone, before any optimisation.
// Each ribbon follows the graph polyline (rod model layout of reference-notes.md §1.2: the
// crossing is the midpoint of the terminal edge, which points along the ribbon's tangent there);
// rest lengths are the straight edge lengths and rest turning angles the geodesic turns of the
// polyline in the plane of the crossing normals. It is the starting point of stage I and lets
// fabrication and rendering run on any graph at once.
#pragma once
#include "weft/design.hpp"
#include "weft/ribbon_network.hpp"

namespace weft {

struct TopologyDesignOptions {
  int resolution = 20;       // rod edges per segment (>= 5)
  double width = 0;          // model units; 0 = a third of the median graph edge (DESIGN §4)
  double thickness = 0;      // model units; 0 = 0.07 x width
  double mmPerUnit = 0;      // 0 = scale the target's largest extent to `sizeMm`
  double sizeMm = 250;       // physical size of the largest bounding-box extent
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();  // target bounding-box extent (for sizeMm)
  double bboxDiagonal = 0;   // target bounding-box diagonal
  DesignInputs inputs;
};

Design makeTopologyDesign(const RibbonNetwork& network, const TopologyDesignOptions& options);

// Signed angle from a to b about the axis n, after projecting both onto the plane normal to n.
double signedAngleAbout(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& n);

}  // namespace weft
