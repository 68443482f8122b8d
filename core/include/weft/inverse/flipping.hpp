// Crossing forces and the over/under flipping heuristic (Ren, Panetta et al. 2021 §6;
// reference-notes.md §8.1, §8.4). The separation force of a crossing is the normal component of
// the force that ribbon A exerts on it, signed so that > 0 means the ribbons pull apart; the paper
// counts only interior (valence-4) crossings. Flipping: repeatedly flip the crossing with the
// largest separation force, re-solve the equilibrium, and keep the flip only if the total
// separation force (sum of the positive parts) drops; stop after a limit.
#pragma once
#include <vector>

#include "weft/inverse/stages.hpp"

namespace weft::inverse {

// SeparationSummary and separationForces(model): weft/inverse/stages.hpp.

struct FlipOptions {
  int maxFlips = 10;      // accepted flips at most
  int maxTrials = 25;     // flips tried at most (rejected ones included)
  std::vector<int> fixedDofs;
};

struct FlipResult {
  StageResult stage;
  std::vector<int> flipped;   // accepted, in order
  std::vector<int> rejected;  // tried and reverted
  SeparationSummary before, after;
};

FlipResult runFlipping(sim::WeaveModel& model, const FlipOptions& options, Progress* progress);

}  // namespace weft::inverse
