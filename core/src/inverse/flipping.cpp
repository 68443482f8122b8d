// Crossing separation forces and the greedy over/under flipping (see weft/inverse/flipping.hpp).
#include "weft/inverse/flipping.hpp"

#include <algorithm>
#include <chrono>
#include <set>

namespace weft::inverse {

SeparationSummary separationForces(const sim::WeaveModel& model) {
  sim::WeaveModel copy = model;  // forces want the source frames at the current state
  copy.updateSourceFrames();
  auto f = copy.crossingForces(kLabelA);
  SeparationSummary s;
  s.normalForce.assign(f.size(), 0.0);
  for (size_t c = 0; c < f.size(); ++c) {
    if (model.network().crossings()[c].valence < 4) continue;
    s.normalForce[c] = f[c].normal;
    if (f[c].normal > 0) {
      s.total += f[c].normal;
      s.max = std::max(s.max, f[c].normal);
      ++s.separating;
    }
  }
  return s;
}

FlipResult runFlipping(sim::WeaveModel& model, const FlipOptions& o, Progress* progress) {
  const auto t0 = std::chrono::steady_clock::now();
  FlipResult res;
  res.before = separationForces(model);
  SeparationSummary cur = res.before;
  std::set<int> tried;
  sim::EquilibriumOptions eo;
  eo.fixedVariables = o.fixedDofs;
  eo.gradientTolerance = 1e-9;
  int trials = 0;
  while ((int)res.flipped.size() < o.maxFlips && trials < o.maxTrials) {
    if (progress && progress->cancelled()) throw Cancelled();
    int best = -1;
    for (size_t c = 0; c < cur.normalForce.size(); ++c)
      if (cur.normalForce[c] > 0 && !tried.count((int)c) && (best < 0 || cur.normalForce[c] > cur.normalForce[best]))
        best = (int)c;
    if (best < 0) break;
    ++trials;
    tried.insert(best);
    const Eigen::VectorXd x = model.getDoFs();
    const std::vector<double> frames = model.sourceFrames();
    const CrossingType old = model.network().crossings()[best].type;
    model.setCrossingType(best, old == CrossingType::AOverB ? CrossingType::BOverA : CrossingType::AOverB);
    sim::EquilibriumResult er = sim::solveEquilibrium(model, eo);
    const bool ok = er.converged || er.gradientNorm < 1e-7;
    SeparationSummary next = ok ? separationForces(model) : cur;
    if (ok && next.total < cur.total) {
      res.flipped.push_back(best);
      cur = next;
    } else {
      model.setCrossingType(best, old);
      model.setSourceFrames(frames);
      model.setDoFs(x);
      res.rejected.push_back(best);
    }
    if (progress)
      progress->report("flip", -1, "tried " + std::to_string(trials) + ", kept " + std::to_string(res.flipped.size()));
  }
  res.after = cur;
  res.stage.iterations = trials;
  res.stage.converged = true;
  res.stage.objective = cur.total;
  res.stage.status = std::to_string(res.flipped.size()) + " flipped, " + std::to_string(res.rejected.size()) +
                     " tried and reverted; separating crossings " + std::to_string(res.before.separating) + " -> " +
                     std::to_string(res.after.separating);
  res.stage.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace weft::inverse
