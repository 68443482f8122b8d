// Statistics of a weave graph that a weaver reads (`weft graph`, `weft inspect`, `weft bench
// graph`): crossings, ribbons, crossings per ribbon, singular holes, ribbon spacing, and the angle
// between the families at the crossings. Designer and automatic graphs get the same numbers.
//
// Holes are the faces of the graph embedded on the surface: at each node the edges are ordered
// around the crossing normal (RibbonNetwork's, consistent between neighbours), and every directed
// edge continues with the next edge around its end node; each cycle is a face. A face is interior
// when all its nodes are valence-4 crossings (faces touching the boundary are partial). Regular
// faces: triangles and hexagons (triaxial kagome), squares (biaxial); interior faces of any other
// side count are the singular holes (pentagons, heptagons, ...). Ribbon spacing: the distance
// between the midpoints of opposite sides of the regular hexagons (triaxial) or squares
// (biaxial), which lie on neighbouring parallel ribbons. Units: model units; angles in degrees.
#pragma once
#include <Eigen/Core>
#include <map>
#include <nlohmann/json.hpp>
#include <vector>

#include "weft/auto_graph.hpp"
#include "weft/ribbon_network.hpp"

namespace weft {

struct WeaveHole {
  int sides = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // centroid of its nodes
};

struct GraphStatsOptions {
  // The pattern; unset = detected (triaxial when interior triangles outnumber squares).
  bool patternGiven = false;
  WeavePattern pattern = WeavePattern::Triaxial;
  // The --spacing L of `weft graph` (model units, > 0): the expected ribbon spacing is
  // L sqrt(3)/2 (triaxial) or L/2 (biaxial). 0: deviations are relative to the median spacing.
  double spacing = 0.0;
};

struct WeaveGraphStats {
  WeavePattern pattern = WeavePattern::Triaxial;
  int crossings = 0, ribbons = 0, closedRibbons = 0, openRibbons = 0, conflicts = 0;
  double crossingsPerRibbonMedian = 0;
  int crossingsPerRibbonMax = 0;
  int faces = 0, interiorFaces = 0;
  std::map<int, int> interiorFacesBySides;  // side count -> interior faces
  std::vector<WeaveHole> singularHoles;     // interior faces of a non-regular side count
  double spacingReference = 0;              // expected ribbon spacing (model units; 0 if none)
  double spacingMedian = 0;                 // measured, model units
  double spacingDeviationMedian = 0, spacingDeviationMax = 0;  // |d / reference - 1|
  int spacingSamples = 0;
  double angleDeviationMean = 0, angleDeviationMax = 0;  // from 60 (triaxial) / 90 (biaxial) degrees
  int angleSamples = 0;                                  // valence-4 crossings

  int singularHoleCount() const { return int(singularHoles.size()); }
  // side count -> singular holes
  std::map<int, int> singularHolesBySides() const;
};

WeaveGraphStats computeWeaveGraphStats(const RibbonNetwork& net, const GraphStatsOptions& options = {});

// JSON object of the stats (keys as the member names in snake_case; holes with positions).
nlohmann::json weaveGraphStatsJson(const WeaveGraphStats& stats);
// Two lines for a terminal: ribbons / holes, spacing / angles.
std::string weaveGraphStatsSummary(const WeaveGraphStats& stats);

}  // namespace weft
