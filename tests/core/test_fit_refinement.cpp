// Fit refinement (weft extension, docs/inverse.md "Fit refinement"): the stage-II objective with
// its centreline samples reweighted towards the worst ribbon corners. The adjoint gradient of the
// reweighted J against central differences of J(x*(p)) (O(h^2)), the weights' normalisation, and
// on the woven cap: the refinement never ends with a worse fit, and makes no crossing separate.
#include <catch2/catch.hpp>
#include <algorithm>

#include "cap_scene.hpp"
#include "test_sim_fd.hpp"
#include "test_support.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"

using namespace weft;
using weft::test::CapScene;
using weft::test::perturbedCapDesign;
using weft::test::tightEquilibrium;

TEST_CASE("fit refinement: sample weights have mean 1, grow with the corner distance, blend 0 is uniform") {
  const std::vector<double> e = {0.0, 0.01, 0.02, 0.04, 0.02};
  const std::vector<double> w = inverse::refinementSampleWeights(e, 4, 1);
  REQUIRE(w.size() == e.size());
  double sum = 0;
  for (double v : w) sum += v;
  CHECK(sum == Approx((double)e.size()).epsilon(1e-12));
  CHECK(w[0] == 0.0);
  CHECK(w[1] < w[2]);
  CHECK(w[2] < w[3]);
  CHECK(w[2] == Approx(w[4]));
  CHECK(w[3] / w[2] == Approx(16.0).epsilon(1e-12));  // (0.04 / 0.02)^4
  const std::vector<double> half = inverse::refinementSampleWeights(e, 4, 0.5);
  for (size_t i = 0; i < e.size(); ++i) CHECK(half[i] == Approx(0.5 + 0.5 * w[i]).epsilon(1e-12));
  for (double v : inverse::refinementSampleWeights(e, 4, 0)) CHECK(v == 1.0);
  for (double v : inverse::refinementSampleWeights({0, 0, 0}, 4, 1)) CHECK(v == 1.0);  // nothing off the surface
}

TEST_CASE("fit refinement: adjoint gradient of the reweighted J matches central differences, error O(h^2)") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  const Eigen::VectorXd p = perturbedCapDesign(sc, 11, 0.05);
  inverse::Stage2Options o;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  const std::vector<double> e = inverse::sampleCornerDistances(m, *sc.surface, J);
  REQUIRE(e.size() == J.samples().size());
  const std::vector<double> w = inverse::refinementSampleWeights(e, 4, 1);
  const double wmax = *std::max_element(w.begin(), w.end()), wmin = *std::min_element(w.begin(), w.end());
  INFO("weights " << wmin << " .. " << wmax);
  REQUIRE(wmax > 100 * wmin);  // far from uniform
  const Eigen::VectorXd x0 = m.getDoFs();
  const Eigen::VectorXd gUniform = J.adjointGradient(m, nullptr, {});
  J.setSampleWeights(w);
  REQUIRE(J.sampleWeights().size() == w.size());
  Eigen::VectorXd g = J.adjointGradient(m, nullptr, {});
  REQUIRE(g.allFinite());
  REQUIRE(g.norm() > 1e-8);
  CHECK((g - gUniform).norm() > 0.01 * g.norm());  // the weights change the gradient
  const Eigen::VectorXd d = weft::test::randomUnitDirection(p.size(), 12);
  const double exact = g.dot(d);
  REQUIRE(std::abs(exact) > 1e-10);
  auto Jat = [&](double h) {
    m.setDoFs(x0);
    m.setDesign(p + h * d);
    tightEquilibrium(m);
    return J.evaluate(m, nullptr, nullptr).total();
  };
  const std::vector<double> err = weft::test::centralDifferenceErrors(Jat, exact, 1e-2, 14);
  INFO("relative errors: " << weft::test::joined(err));
  CHECK(*std::min_element(err.begin(), err.end()) <= 1e-6);
  CHECK(err[1] < 0.35 * err[0]);
  CHECK(err[2] < 0.35 * err[1]);
  // the weighted target Hessian in x against central differences of the weighted x-gradient
  m.setDoFs(x0);
  m.setDesign(p);
  tightEquilibrium(m);
  J.adjointGradient(m, nullptr, {});
  const Eigen::VectorXd dx = 1e-3 * weft::test::randomUnitDirection(m.numSimDofs(), 13);
  const Eigen::VectorXd xs = m.getDoFs();
  auto targetGrad = [&](const Eigen::VectorXd& x) {
    m.setDoFs(x);
    Eigen::VectorXd gx, gp;
    const double saved = J.elasticWeight();
    J.elasticWeight() = 0;  // the target term's x-gradient alone (plus the zero contact term)
    J.evaluate(m, &gx, &gp);
    J.elasticWeight() = saved;
    return gx;
  };
  const Eigen::VectorXd fd = (targetGrad(xs + dx) - targetGrad(xs - dx)) / 2.0;
  m.setDoFs(xs);
  const Eigen::VectorXd hv = J.targetHessianProduct(dx);
  REQUIRE(hv.norm() > 0);
  CHECK((hv - fd).norm() <= 1e-3 * hv.norm());
}

TEST_CASE("fit refinement on the cap: the fit never ends worse, kept rounds lower it, nothing separates anew") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  REQUIRE(weft::test::runCapStage1(sc).converged);
  inverse::Stage2Options s2;
  s2.attractionSchedule = {0.0316, 1e-5};
  s2.maxIterationsPerPhase = 40;
  inverse::runStage2(m, sc.surface, sc.targets, s2, {}, nullptr);
  const sim::WeaveModel start = m;
  const inverse::SeparationSummary before = inverse::separationForces(m);
  inverse::FitRefinementOptions fo;
  fo.design = s2;
  fo.rounds = 3;
  fo.evaluationsPerRound = 15;
  std::vector<std::string> phases;
  const inverse::FitRefinementResult r = inverse::runFitRefinement(
      m, sc.surface, sc.targets, fo, [&](const inverse::IterationRecord& ir) { phases.push_back(ir.stage + ir.phase); },
      nullptr);
  INFO(r.stage.status);
  REQUIRE(r.stage.converged);
  REQUIRE(!r.rounds.empty());
  CHECK(m.getDoFs().allFinite());
  CHECK(r.simFitAfter <= r.simFitBefore);
  CHECK(std::isfinite(r.objectiveAfter));
  // the kept state is the one measured: the default measure is the largest sample-corner distance
  inverse::DesignObjective probe(m, sc.surface, sc.targets, s2);
  const std::vector<double> e = inverse::sampleCornerDistances(m, *sc.surface, probe);
  CHECK(*std::max_element(e.begin(), e.end()) == Approx(r.simFitAfter).epsilon(1e-6));
  int kept = 0;
  for (const auto& round : r.rounds) kept += round.accepted;
  CHECK(kept == r.acceptedRounds);
  // on this cap after a short stage II the worst corners do come closer (measured 0.0144 -> 0.0124)
  CHECK(r.acceptedRounds >= 1);
  CHECK(r.simFitAfter < 0.95 * r.simFitBefore);
  // only the first dropped round ends the refinement
  for (size_t k = 0; k + 1 < r.rounds.size(); ++k) CHECK(r.rounds[k].accepted);
  CHECK(std::find(phases.begin(), phases.end(), "refine1") != phases.end());
  const inverse::SeparationSummary after = inverse::separationForces(m);
  for (size_t c = 0; c < after.normalForce.size(); ++c)
    if (before.normalForce[c] <= 0) CHECK(after.normalForce[c] <= 0);
  // accumulated weights (Lawson): from the same start, the same guarantee
  m = start;
  fo.accumulate = true;
  const inverse::FitRefinementResult ra = inverse::runFitRefinement(m, sc.surface, sc.targets, fo, {}, nullptr);
  INFO(ra.stage.status);
  CHECK(ra.stage.status.find("accumulated") != std::string::npos);
  CHECK(ra.simFitBefore == Approx(r.simFitBefore).epsilon(1e-9));
  CHECK(ra.simFitAfter <= ra.simFitBefore);
  CHECK(m.getDoFs().allFinite());
}
