// Editing the over/under of an optimised design (the UI's "click a crossing to flip it"): rebuild
// the design's simulation from design.json (graph, resolution, material, widths, attraction at the
// final stage-II weight 1e-5, the saved x, p and reference frames), flip crossings with
// sim::WeaveModel::setCrossingType, re-solve the equilibrium with the design's parameters (fixed
// boundary included) and write the new state back: crossing types, positions, normals, separation
// forces, ribbons (points, normals, over flags), x, p, frames and the fit metrics.
// The rest shapes p are not changed (no re-optimisation): a flip that makes the fit worse shows
// up in sim_fit. Units: model units; forces as in sim::WeaveModel::crossingForces.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"
#include "weft/progress.hpp"

namespace weft {

struct DesignEditInputs {
  std::string graphPath;                        // the design's graph OBJ (resolved by the caller)
  std::shared_ptr<const TriangleMesh> target;   // for the attraction term and sim_fit; may be null
  int threads = 0;                              // 0 = all cores
};

struct CrossingEditResult {
  Design design;              // the edited design (equal to the input's state where nothing changed)
  std::vector<int> flipped;   // crossing ids whose type changed
  bool converged = false;     // the re-solved equilibrium converged
  std::string status;         // short human-readable outcome
  int newtonIterations = 0;
  double gradientNorm = 0;    // of the free variables at the result
  double seconds = 0;
  int separating = 0;         // interior crossings with separation force > 0 after the edit
  double maxSeparation = 0;
};

// True when `design` holds an optimised state (x and p) that the edit functions can rebuild.
bool designIsEditable(const Design& design);

// Flips every crossing in `crossingIds` (AOverB <-> BOverA; a passthrough becomes AOverB) and
// re-solves the equilibrium. Throws InputError when the design is not editable, the graph does not
// match (hash or crossing count) or an id is out of range; weft::Cancelled when cancelled.
CrossingEditResult flipCrossingsAndSolve(const Design& design, const std::vector<int>& crossingIds,
                                         const DesignEditInputs& inputs, Progress* progress);

// inverse::runFlipping on the design (greedy: flip the most separating crossing, re-solve, keep it
// only if the total separation drops). `flipped` lists the kept flips.
CrossingEditResult flipSeparatingCrossings(const Design& design, const DesignEditInputs& inputs,
                                           Progress* progress, int maxFlips = 10);

}  // namespace weft
