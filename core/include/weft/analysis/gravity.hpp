// Equilibrium of a weave under self-weight with supports (weft check --gravity).
//
// The load is the potential V(x) = f . x, f = -c m_i u on the position DoFs (u the up direction,
// m_i the rod volume lumped at each free vertex, the terminal edges' vertices lumped at their
// crossing's centre, c = weight per unit volume in model energy units): a constant gradient and a
// zero Hessian, so the loaded equilibrium is a Newton solve of E(x) + f . x with the supports'
// DoFs fixed. Lumping the terminal vertices at the crossing centre moves their weight by half an
// edge along the ribbon (the two vertices' moments cancel to first order) and by thickness / 2
// along the normal. Physical units (gravityLoadPerVolume): E is read in MPa (the design's
// youngModulus; the authors' 2000 is a 2 GPa plastic), lengths through Design::mmPerUnit.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "weft/sim/weave_model.hpp"

namespace weft::analysis {

// Rod volume (model units^3) lumped on the position DoFs: numSimDofs values, the volume on each
// of the three components of every free vertex and crossing centre, zero elsewhere. Shared
// terminal edges (a ribbon passing through a crossing) count once.
Eigen::VectorXd lumpedVolume(const sim::WeaveModel& model);

// f for a weight per unit volume c (model energy / length^4) acting along -up.
Eigen::VectorXd gravityForce(const sim::WeaveModel& model, double c, const Eigen::Vector3d& up);

// c in model energy units per model length^4 for a density (kg/m^3), standard gravity, the
// design's scale (mm per model unit) and Young's modulus given (Pa) vs the model's E (model units).
double gravityLoadPerVolume(double densityKgM3, double mmPerUnit, double youngPa, double modelYoung);

// Crossings supporting the weave: "bottom" / "top" = the crossings whose height along up lies
// within band x (height extent) of the lowest / highest one, the band widened to hold at least 3
// crossings; "ids:1,2,3" = those crossings.
// Throws InputError on an unknown spec or id.
std::vector<int> supportCrossings(const sim::WeaveModel& model, const std::string& spec, const Eigen::Vector3d& up,
                                  double band = 0.02);
// The position DoFs (3 per crossing) of the given crossings.
std::vector<int> crossingPositionDofs(const sim::WeaveModel& model, const std::vector<int>& crossings);

struct LoadedSolveOptions {
  std::vector<int> fixedVariables;
  double relativeTolerance = 1e-9;  // stop at |g_free| <= tol x |f_free|
  int maxIterations = 100;
};
struct LoadedSolveResult {
  bool converged = false;
  std::string status;
  int iterations = 0, factorizations = 0;
  double gradientNorm = 0, loadNorm = 0, seconds = 0;
};

// Minimises model.energy() + f . x over the free DoFs from the current state (Newton with the
// lumped-mass shift when H is indefinite, Armijo backtracking); leaves the model at the result.
LoadedSolveResult solveLoadedEquilibrium(sim::WeaveModel& model, const Eigen::VectorXd& f,
                                         const LoadedSolveOptions& options = {});

// Per rod vertex displacement between two states of the same model (|x_after - x_before| over
// every segment's points), concatenated segment by segment.
std::vector<double> vertexDisplacements(const sim::WeaveModel& before, const sim::WeaveModel& after);

}  // namespace weft::analysis
