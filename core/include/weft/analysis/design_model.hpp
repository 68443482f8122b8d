// The simulation of a saved design, rebuilt for the physical checks (weft check, weft compare):
// the same network, resolution, material, widths, design variables p, reference frames and
// equilibrium state x as design.json holds, but with no attraction to the target (the built weave
// is held by nothing but its own elasticity and whatever supports a check adds). Also the ribbon
// mid-surface OBJ writer the checks use for mode shapes and sagged states.
// Units: model units throughout; Design::mmPerUnit converts lengths to millimetres.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"

namespace weft::analysis {

// The design's graph file: `flag` if given, else inputs.graph as written or relative to the
// design's folder. Throws InputError when none exists or its hash differs from inputs.graphHash.
std::string resolveDesignGraph(const Design& design, const std::string& designPath, const std::string& flag = "");

// A WeaveModel at the design's saved state (no attraction). Throws InputError when the design has
// no optimised state or does not match the graph.
// straightStrips: the model's straight-ribbon initial state instead (rest lengths from the graph's
// node distances, zero rest curvature, straight segments between the nodes; the same network,
// material and widths), the weave of stock straight strips on the same graph.
std::unique_ptr<sim::WeaveModel> rebuildDesignModel(const Design& design, const std::string& graphPath,
                                                    const std::string& designPath, int threads = 1,
                                                    bool straightStrips = false);

// The design with its ribbons' geometry (points, normals) and crossings taken from the model's
// current state; p, x and the frames are updated too.
Design designAtModelState(const Design& design, const sim::WeaveModel& model);

// Ribbon mid-surfaces (centreline +- w/2 d1) as OBJ text: two vertices per centreline vertex, two
// triangles per edge; `header` is written first as "# " comment lines.
std::string ribbonSurfaceObj(const Design& design, const std::string& header = "");

// The same surfaces as a triangle mesh (e.g. a reference to colour a deformed weave against).
TriangleMesh ribbonSurfaceMesh(const Design& design);

// The equilibrium of the weave on its own, from its current state: Newton without attraction,
// the 6 rigid-motion DoFs (position, rotation) of the crossing nearest the crossings' centroid
// pinned against drift (at an equilibrium of a free weave its reaction is zero).
struct Relaxation {
  sim::EquilibriumResult solve;
  int pinnedCrossing = -1;
  double maxMove = 0;  // largest rod-vertex move (model units)
};
Relaxation relaxWithoutAttraction(sim::WeaveModel& model);

// Per-ribbon centreline vertex positions of a design, concatenated ribbon by ribbon.
std::vector<Eigen::Vector3d> designCentrelinePoints(const Design& design);

}  // namespace weft::analysis
