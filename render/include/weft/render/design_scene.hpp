// From a Design to drawable geometry: ribbon boxes along the woven centerlines, colour schemes,
// crossing positions for labels and markers, and the optional translucent target.
//
// Ribbon mesh: every rod edge is a box of width x thickness oriented by its material frame
// (d2 = the design's per-edge normal, d1 = d2 x tangent); consecutive boxes share an averaged
// cross-section at each vertex so the ribbon is one smooth band with sharp box edges. Where a
// design's centerlines do not already sit a thickness apart at a crossing (e.g. a topology-only
// design whose centerlines lie on the graph) the display geometry pushes each ribbon to its
// over/under side with a smooth bump (radius 1.5 widths), so over/under is visible everywhere.
// The Design itself is never modified. All lengths in model units; mm via Design::mmPerUnit.
#pragma once
#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/renderer.hpp"

namespace weft::render {

struct RibbonGeometry {
  bool closed = false;
  std::vector<Eigen::Vector3d> points;  // display centerline, one per design point
  std::vector<Eigen::Vector3d> d1, d2;  // per vertex (averaged) width and normal directions
  std::vector<double> halfWidth;        // per vertex
  std::vector<double> arclength;        // per vertex, from the first point
};

struct CrossingGeometry {
  int id = -1;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // between the two ribbons' centerlines
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  int overRibbon = -1, underRibbon = -1;  // ribbon indices (into Design::ribbons); -1 = unknown
  bool passthrough = false;
};

struct DesignGeometry {
  double thickness = 0;  // used for the boxes (Design::thickness, or 7% of the width if 0)
  double meanWidth = 0;
  std::vector<RibbonGeometry> ribbons;      // parallel to Design::ribbons
  std::vector<CrossingGeometry> crossings;  // parallel to Design::crossings
  std::map<int, int> ribbonIndexById;
  std::vector<Eigen::Vector3d> allPoints() const;  // every centerline point (for camera fits)
};

DesignGeometry buildDesignGeometry(const Design& design);

// Per-vertex colour callback: (ribbon index, centerline vertex index, world position) -> RGBA.
using RibbonColorFn = std::function<Eigen::Vector4f(int ribbon, int vertex, const Eigen::Vector3d&)>;

// Box mesh of one ribbon (four sides, end caps on open ribbons).
MeshBuffer ribbonMesh(const DesignGeometry& geometry, int ribbon, const RibbonColorFn& color);

// Target surface as a translucent, non-shadowing mesh (smooth vertex normals).
MeshBuffer targetMesh(const TriangleMesh& mesh, const Eigen::Vector4f& rgba);

// --- colours -------------------------------------------------------------------------------
// One palette colour per ribbon such that ribbons that cross each other get different colours
// (greedy colouring by decreasing number of crossings over a 12-colour qualitative palette).
std::vector<Eigen::Vector3f> ribbonPalette(const Design& design);
// Perceptual sequential map (viridis), t in [0, 1].
Eigen::Vector3f viridis(double t);
// Number of crossings between every pair of ribbon indices (symmetric, diagonal = self-crossings).
std::vector<std::vector<int>> crossingCounts(const Design& design);

}  // namespace weft::render
