// Design: the product of `weft design` and the input of fab, render and guide.
//
// It holds, per ribbon, the planar rest shape (what is cut) and the woven 3D geometry (what is
// seen), plus crossings with over/under. Everything is in model units; `mmPerUnit` converts.
//
// Planar rest shape convention (one entry per rod edge along the ribbon, in ribbon order):
//   restLengths[k]   rest length of edge k (> 0)
//   turningAngles[k] signed in-plane turn (radians, counter-clockwise positive seen from the
//                    ribbon normal d2) applied *before* edge k; turningAngles[0] = 0 for an open
//                    ribbon, and for a closed ribbon it is the turn from the last edge to edge 0.
//   widths[k]        ribbon width on edge k
// Integrating heading += turningAngles[k]; P[k+1] = P[k] + restLengths[k] (cos, sin)(heading)
// gives the planar centerline (reference-notes.md §9.2).
//
// 3D geometry convention: points are the centerline vertices (edges+1 of them for an open ribbon,
// `edges` for a closed one, edge k joining point k and point (k+1) mod count); normals[k] is the
// unit ribbon normal d2 of edge k (the width direction is d1 = normal x tangent).
//
// design.json (schema "weft.design/1") stores all of this plus the optimisation variables p and x
// so that loading a design reproduces the equilibrium without re-optimising.
#pragma once
#include <Eigen/Core>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace weft {

struct RibbonCrossingRef {
  int crossing = -1;     // crossing id (Design::crossings index)
  double arclength = 0;  // rest arclength from the ribbon's start to the crossing centre
  int edge = -1;         // the rod edge (ribbon edge index) whose midpoint is the crossing
  bool over = true;      // this ribbon lies on the +normal side of the crossing
};

struct DesignRibbon {
  int id = 0;
  std::string label;  // "R1", "R2", ... as printed on cut parts and in the guide
  bool closed = false;
  std::vector<int> segments;  // network segment ids, in order
  std::vector<double> restLengths, turningAngles, widths;
  std::vector<RibbonCrossingRef> crossings;  // in order along the ribbon
  std::vector<Eigen::Vector3d> points;       // woven centerline
  std::vector<Eigen::Vector3d> normals;      // per edge, d2
  double totalRestLength() const;
};

struct DesignCrossing {
  int id = 0;
  int node = -1;  // graph node
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  int ribbonA = -1, ribbonB = -1;  // ribbon ids at labels A and B (may be equal: self-crossing)
  int type = 1;                    // CrossingType: +1 A over B, -1 B over A, 0 passthrough
  double separationForce = 0;      // normal force f_n (> 0 = pulling apart), 0 if not computed
  bool feature = false;            // feature crossing (weighted x100 in attraction)
};

struct DesignInputs {
  std::string target, targetHash;  // path and content hash (FNV-1a 64, hex)
  std::string graph, graphHash;
};

struct Design {
  std::string schema = "weft.design/1";
  DesignInputs inputs;
  int resolution = 20;       // rod edges per segment
  double thickness = 0;      // model units
  double mmPerUnit = 1;      // physical scale
  double youngModulus = 2000, poisson = 0.3;
  double bboxDiagonal = 0;   // of the target surface
  std::vector<DesignRibbon> ribbons;
  std::vector<DesignCrossing> crossings;
  std::vector<double> p, x;  // design and simulation variables (empty if not optimised)
  // The simulation's reference frames that the angles in x are measured against (opaque, from
  // sim::WeaveModel::sourceFrames()); with x they restore the equilibrium exactly on reload.
  std::vector<double> sourceFrames;
  std::map<std::string, double> metrics;  // sim_fit, mean_fit, ... as last computed
  nlohmann::json parameters = nlohmann::json::object();  // every option the run used
  std::string stage = "topology";         // last stage that produced this design
};

// Reads and validates design.json; throws InputError naming the file (and the field) on a
// missing/wrong-schema/truncated/inconsistent file.
Design loadDesign(const std::string& path);
// The same on bytes in memory (`name` is used in messages; for fuzzing and tests).
Design parseDesign(const std::string& bytes, const std::string& name);
// Writes design.json atomically (temporary file + rename).
void saveDesign(const Design& design, const std::string& path);
// The bytes saveDesign writes (for writers that stage several files as one set).
std::string designJsonText(const Design& design);

// Removes what depends on the run rather than the problem from design.parameters: wall and CPU
// times (keys ending in "seconds", at any depth) and the thread count. design.json is then the
// same bytes for the same inputs and options (report.json keeps the timings).
void stripRunTimings(Design& design);

// Throws InputError("WHAT: not written: field 'a.b[3]' is not a finite number") when j holds a
// NaN, an infinity or a null: every JSON writer checks this before writing (JSON has no inf/NaN).
void requireFiniteJson(const nlohmann::json& j, const std::string& what);

// Hash of what a design's cut parts depend on (rest shapes, widths, crossing marks, over/under,
// thickness, scale; FNV-1a 64, 16 hex digits): what fab_report.json records of the design it was
// made from, so that `weft guide --fab` can check the pair.
std::string designContentHash(const Design& design);

// Content hash used in design.json (FNV-1a 64 of the file bytes, 16 hex digits; "" if unreadable).
std::string hashFile(const std::string& path);

}  // namespace weft
