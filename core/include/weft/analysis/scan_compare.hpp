// Comparing a scan of the built weave with the predicted one (weft compare): rigid registration of
// the scan points to the design's ribbon mid-surfaces, then the paper's scan fit (Table 1: the
// largest distance / the bounding-box diagonal) with the mean, the 95th percentile and the same
// per ribbon.
//
// Registration (docs/sim.md §9.3): the scan's centroid onto the weave's, then 28 starting
// rotations (the 4 proper sign choices of the principal axes matched to the weave's, and the 24
// rotations of the cube for shapes whose principal axes are not distinct), each refined by a few
// point-to-plane ICP iterations on a subsample; the best start (least trimmed mean squared
// distance) is refined by point-to-plane ICP on all points. Closest points are exact projections
// onto the ribbon triangles (SurfaceQuery's AABB tree); pairs farther than `trim` x the median
// distance are left out of each ICP step (a bump or stray points do not pull the fit).
// Units: the design's model units (scan points are converted before the call).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "weft/design.hpp"

namespace weft::analysis {

struct ScanCompareOptions {
  int startIterations = 8;       // ICP iterations per starting rotation
  int startSamples = 2000;       // scan points used to rank the starts
  int maxIterations = 100;       // final ICP
  int maxPoints = 30000;         // final ICP subsample (all distances are measured on every point)
  double trim = 2.5;             // pairs beyond trim x median distance are not fitted
  double tolerance = 1e-9;       // stop when the step moves points by less than tol x diagonal
};

struct RibbonDeviation {
  int ribbon = -1;
  std::string label;
  int points = 0;
  double max = 0, mean = 0, p95 = 0;  // model units
};

struct ScanCompareResult {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // design point = rotation x scan + translation
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  int iterations = 0;
  int bestStart = -1;
  double rms = 0;                     // of the pairs kept by the last ICP step, model units
  double max = 0, mean = 0, p95 = 0;  // scan point -> ribbon surface distances, model units
  double diagonal = 1;                // normaliser (Design::bboxDiagonal)
  std::vector<RibbonDeviation> ribbons;
  std::vector<double> distances;      // per scan point
  std::vector<int> ribbonOfPoint;     // per scan point (Design::ribbons index)
};

ScanCompareResult compareScan(const Design& design, const std::vector<Eigen::Vector3d>& scan,
                              const ScanCompareOptions& options = {});

// Scan points from a PLY (ascii or binary little/big endian; the vertex element's x, y, z; other
// elements ignored) or an OBJ (v lines). Throws InputError (file, line, what) on malformed input.
std::vector<Eigen::Vector3d> readScanPoints(const std::string& path);

}  // namespace weft::analysis
