// Straight strips (Stage1Options / Stage2Options::straight): the rest curvatures are zero after
// stages I and II and only rest lengths move. (On this small cap the grid lines are nearly
// geodesic: the straight design fits as well as the curved one, 0.0154 vs 0.0162 max distance, so
// the fit comparison belongs to the reference models, not to this test.)
#include <catch2/catch.hpp>

#include "core/cap_scene.hpp"

namespace {

using namespace weft;

double maxKappa(const sim::WeaveModel& m) {
  double k = 0;
  for (int s = 0; s < m.numSegments(); ++s)
    for (int i = 1; i < m.resolution(); ++i) k = std::max(k, std::abs(m.getDesign()[m.restKappaIndex(s, i)]));
  return k;
}

// Largest distance of the free centreline vertices to the target (model units).
double maxDistance(const sim::WeaveModel& m, const SurfaceQuery& q) {
  double d = 0;
  for (int s = 0; s < m.numSegments(); ++s)
    for (const auto& p : m.segmentPoints(s)) d = std::max(d, std::sqrt(q.squaredDistance(p)));
  return d;
}

struct Outcome {
  double kappa = 0, fit = 0, lengthChange = 0;
};

Outcome design(bool straight) {
  test::CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  inverse::initializeDesignFromSurface(m, *sc.surface);
  const Eigen::VectorXd p0 = m.getDesign();
  m.setAttractionWeight(1e-5);
  inverse::Stage1Options s1;
  s1.restLengthWeight = 0.1;
  s1.smoothingWeight = 10;
  s1.straight = straight;
  auto r1 = inverse::runStage1(m, s1, nullptr, nullptr);
  CHECK(r1.converged);
  sim::solveEquilibrium(m, {});
  inverse::Stage2Options s2;
  s2.attractionSchedule = {1e-5};
  s2.maxIterationsPerPhase = 15;
  s2.straight = straight;
  inverse::runStage2(m, sc.surface, sc.targets, s2, nullptr, nullptr);
  Outcome o;
  o.kappa = maxKappa(m);
  o.fit = maxDistance(m, *sc.surface);
  for (int s = 0; s < m.numSegments(); ++s)
    o.lengthChange = std::max(o.lengthChange, std::abs(m.getDesign()[m.restLengthIndex(s)] - p0[m.restLengthIndex(s)]));
  return o;
}

}  // namespace

TEST_CASE("straight strips: rest curvatures stay zero, rest lengths move", "[inverse][straight]") {
  const Outcome curved = design(false), straight = design(true);
  INFO("curved: max kappa " << curved.kappa << ", fit " << curved.fit << "; straight: max kappa " << straight.kappa
                            << ", fit " << straight.fit << ", max rest-length change " << straight.lengthChange);
  CHECK(curved.kappa > 1e-3);
  CHECK(straight.kappa == 0.0);
  CHECK(straight.lengthChange > 1e-6);
  CHECK(std::isfinite(straight.fit));
  CHECK(straight.fit < 0.1);
}
