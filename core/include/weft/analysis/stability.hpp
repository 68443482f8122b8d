// Stability of a weave equilibrium: the smallest eigenvalues of the elastic Hessian in the lumped
// mass metric (H v = lambda M v, M = WeaveModel::lumpedMassDiagonal(), the metric the Newton
// solver shifts by), with the rigid motions removed, and a verdict.
//
// Method (docs/sim.md §9): K = M^-1/2 H M^-1/2 restricted to the free DoFs; with no fixed DoFs
// the 6 rigid motions (rigidMotionBasis, exact null vectors of H at an equilibrium of the elastic
// energy) are deflated by the M-orthogonal projection P. Spectra's Lanczos runs on the operator
// P (K - sigma I)^-1 P, applied through one sparse LL^T of H - sigma M (SymmetricSolver): sigma
// starts just below 0 and moves down by 10x until H - sigma M factors, so sigma lies below the
// whole spectrum even when H is indefinite, and within a factor 10 of a negative lambda_min.
// The largest eigenvalues mu of the operator give lambda = sigma + 1 / mu.
// Units: lambda in E / (rho length^2) with rho = 1 (model units), i.e. squared angular
// frequencies of the free vibration; `relative` = lambda / scale, scale = median of H_ii / M_ii.
#pragma once
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/sim/weave_model.hpp"

namespace weft::analysis {

struct StabilityOptions {
  int modes = 4;                    // eigenvalues wanted (smallest first)
  std::vector<int> fixedVariables;  // x indices held (supports); empty = free weave
  // Deflate the 6 rigid motions by projection (default: only when nothing is fixed).
  enum class Rigid { Auto, Deflate, Keep } rigid = Rigid::Auto;
  // Verdict on lambda_min / scale: below -unstableBelow: "unstable"; below marginalBelow:
  // "marginal"; else "stable" (documented and measured in docs/sim.md §9).
  double unstableBelow = 1e-11;
  double marginalBelow = 1e-9;
  int maxIterations = 1000;
  double tolerance = 1e-10;  // Spectra's relative tolerance on the operator's eigenvalues
};

struct StabilityResult {
  bool converged = false;
  std::string status;  // "converged", "not converged", "factorisation failed"
  std::string verdict;  // "stable", "marginal", "unstable"
  std::vector<double> eigenvalues;  // smallest first
  std::vector<double> relative;     // eigenvalues / scale
  // Mode shapes as x displacements (numSimDofs each, zero on fixed DoFs), M-normalised.
  std::vector<Eigen::VectorXd> modes;
  double scale = 0;          // median H_ii / M_ii over the free DoFs
  double shift = 0;          // sigma
  int factorizations = 0;
  int rigidModesRemoved = 0;
  double rigidResidual = 0;  // max_i |H r_i| / (max|H_ii| |r_i|) of the rigid basis (~0 at equilibrium)
  double gradientNorm = 0;   // |g_free| of the state analysed
  int iterations = 0, operatorApplications = 0;
  double seconds = 0;
};

// Infinitesimal rigid motions at the model's current state: 3 translations and 3 rotations about
// the coordinate axes through the origin, as x vectors (positions r -> a, a x r; edge angles
// theta -> a . t; joint rotations omega -> a). Exact tangents of the rigid orbit when the source
// frames are current (omega = 0, after updateSourceFrames()).
std::array<Eigen::VectorXd, 6> rigidMotionBasis(const sim::WeaveModel& model);

// The model must be at (or near) an equilibrium of its energy; it is copied and its source
// frames re-centred, the caller's model is not changed.
StabilityResult analyzeStability(const sim::WeaveModel& model, const StabilityOptions& options = {});

std::string stabilityVerdict(double relativeMin, const StabilityOptions& options);

// Largest position change of a DoF vector over the free rod vertices and crossing centres.
double maxPositionChange(const sim::WeaveModel& model, const Eigen::VectorXd& dx);

// The model copied and moved along `mode` so that its largest position change is `amplitude`
// (model units): the weave deformed along a mode shape, for display.
sim::WeaveModel displacedAlong(const sim::WeaveModel& model, const Eigen::VectorXd& mode, double amplitude);

// One call for a finished design (weft bench design, report fields): rebuilt from its graph,
// relaxed without attraction, analysed. `designPath` only names the design in messages.
StabilityResult designStability(const Design& design, const std::string& designPath, const std::string& graphPath,
                                const StabilityOptions& options = {});

// A saved design's K-th softest mode (1-based) for display: the design rebuilt from its graph,
// relaxed without attraction (relaxWithoutAttraction), analysed, and moved along the mode so that
// its largest move is amplitude x bbox diagonal. Throws InputError if fewer modes converged.
struct DesignModeShape {
  Design reference;  // the relaxed weave
  Design deformed;   // the weave moved along the mode
  StabilityResult stability;
};
DesignModeShape designModeShape(const Design& design, const std::string& designPath, const std::string& graphFlag,
                                int mode, double amplitude = 0.05);

}  // namespace weft::analysis
