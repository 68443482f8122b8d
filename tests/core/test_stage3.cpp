// Stage III (Ren, Panetta et al. 2021 §5.3; reference-notes §8.2-§8.3) on a small woven cap:
//  * the adjoint gradient of the full stage-III objective J + w_c C at x*(p) matches central
//    differences of it (relative error <= 1e-6 at the best step, O(h^2) seen), with the normal
//    activation on at several crossings;
//  * on a weave with separating crossings, runStage3 lowers the total separation force and keeps
//    the centreline fit within a factor 1.5 of its start (+ 0.2% of the bounding-box diagonal);
//  * the Gauss-Newton rows of the contact term, a_k = df_n,k/dp at equilibrium (adjoint state
//    sensitivity), match central differences of f_n,k(x*(p)) (O(h^2)); the Gauss-Newton product
//    adds exactly sum_k w_c w_n a_k a_k^T v over the active crossings (per-crossing thresholds);
//    with the residuals (f_n - eps)_+ tiny it equals the Hessian of J = w_c C at equilibrium
//    (central differences of the adjoint gradient);
//  * the constrained method (augmented Lagrangian) ends with no separating interior crossing, and
//    with no evaluation budget it reports the failure (finite state, nothing thrown);
//  * without separating crossings it is skipped and leaves the design alone.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "cap_scene.hpp"
#include "test_sim_fd.hpp"
#include "fixtures.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/inverse/contact.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

using namespace weft;
using weft::test::CapScene;
using weft::test::tightEquilibrium;

namespace {

std::vector<double> normalForces(const sim::WeaveModel& m) {
  const auto G = m.crossingGradients(kLabelA);
  std::vector<double> fn;
  for (int c = 0; c < m.numCrossings(); ++c) {
    const double s = m.network().crossings()[c].type == CrossingType::AOverB ? 1.0 : -1.0;
    fn.push_back(-s * m.crossingNormal(c).dot(G[c].head<3>()));
  }
  return fn;
}

// the middle of the widest gap between consecutive sorted values in the middle half
double thresholdInGap(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t best = v.size() / 2;
  double gap = -1;
  for (size_t k = v.size() / 4; k + 1 < v.size() && k <= 3 * v.size() / 4; ++k)
    if (v[k + 1] - v[k] > gap) {
      gap = v[k + 1] - v[k];
      best = k;
    }
  return 0.5 * (v[best] + v[best + 1]);
}

double centrelineFit(const sim::WeaveModel& m, const SurfaceQuery& s) {
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k < m.numSegments(); ++k)
    for (auto& p : m.segmentPoints(k)) pts.push_back(p);
  return s.maxDistance(pts);
}

}  // namespace

TEST_CASE("stage III adjoint gradient of J + w_c C matches central differences, error O(h^2)", "[stage3]") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  const Eigen::VectorXd p = weft::test::perturbedCapDesign(sc, 19, 0.05);
  std::mt19937 rng(20);
  std::normal_distribution<double> N01;
  m.updateSourceFrames();
  inverse::Stage2Options o;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  inverse::ContactWeights cw;
  // torque weight 0 as in the authors' driver: the torque, unlike the force, depends on the
  // rotation parametrisation at first order (tau(omega) = J_l(omega)^T tau_centred), so J + C with
  // w_tau != 0 is exact only at fixed frames (test_contact.cpp checks that)
  cw.boundaryNormal = 2;  // boundary crossings too: more active terms
  cw.boundaryTangential = 0.5;
  const std::vector<double> fn = normalForces(m);
  cw.threshold = thresholdInGap(fn);
  int active = 0;
  for (double v : fn) active += v > cw.threshold;
  INFO(active << " of " << fn.size() << " crossings active");
  REQUIRE(active >= 3);
  REQUIRE(active < int(fn.size()));
  auto contact = std::make_shared<inverse::ContactObjective>(m, cw);
  const double C0 = contact->evaluate(m, nullptr, nullptr);
  REQUIRE(C0 > 0);
  const double J0 = J.evaluate(m, nullptr, nullptr).total();
  J.setContact(contact, 0.2 * J0 / C0);  // the contact part a fifth of the stage-II part
  const Eigen::VectorXd x0 = m.getDoFs();
  inverse::DesignObjectiveParts parts;
  Eigen::VectorXd g = J.adjointGradient(m, &parts, {});
  REQUIRE(parts.contact == Approx(0.2 * J0).epsilon(1e-9));
  REQUIRE(g.allFinite());
  // the contact term matters in the gradient: the stage-II part alone differs
  J.contactWeight() = 0;
  Eigen::VectorXd g2 = J.adjointGradient(m, nullptr, {});
  J.contactWeight() = 0.2 * J0 / C0;
  REQUIRE((g - g2).norm() > 1e-3 * g.norm());
  Eigen::VectorXd d(p.size());
  for (int i = 0; i < d.size(); ++i) d[i] = N01(rng);
  d /= d.norm();
  const double exact = g.dot(d);
  REQUIRE(std::abs(exact) > 1e-10);
  auto Jat = [&](double h) {
    m.setDoFs(x0);
    m.setDesign(p + h * d);
    tightEquilibrium(m);
    m.updateSourceFrames();
    return J.evaluate(m, nullptr, nullptr).total();
  };
  const std::vector<double> err = weft::test::centralDifferenceErrors(Jat, exact);
  const double best = *std::min_element(err.begin(), err.end());
  INFO("relative errors: " << weft::test::joined(err));
  CHECK(best <= 1e-6);
  bool secondOrder = false;
  for (size_t k = 0; k + 1 < err.size(); ++k)
    if (err[k] > 30 * best && err[k] / err[k + 1] > 3.0 && err[k] / err[k + 1] < 5.0) secondOrder = true;
  CHECK(secondOrder);
}

TEST_CASE("contact Gauss-Newton rows a_k = df_n/dp at equilibrium match central differences", "[stage3]") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  const Eigen::VectorXd p = weft::test::perturbedCapDesign(sc, 23, 0.05);
  m.updateSourceFrames();
  const std::vector<double> fn = normalForces(m);
  // per-crossing thresholds: every other interior crossing active (eps = f_n - 1e-3), the rest not
  inverse::ContactWeights cw;
  cw.tangential = 0;
  cw.thresholds.resize(fn.size());
  std::vector<int> expectActive;
  for (size_t c = 0; c < fn.size(); ++c) {
    const bool interior = m.network().crossings()[c].valence == 4;
    const bool on = interior && c % 2 == 0;
    cw.thresholds[c] = on ? fn[c] - 1e-3 : fn[c] + 1e-3;
    if (on) expectActive.push_back((int)c);
  }
  REQUIRE(expectActive.size() >= 2);
  inverse::Stage2Options o;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  J.setContact(std::make_shared<inverse::ContactObjective>(m, cw), 3.0);
  J.adjointGradient(m, nullptr, {});
  REQUIRE(J.contactJacobianCrossings() == expectActive);
  const Eigen::VectorXd d = weft::test::randomUnitDirection((int)p.size(), 24);
  const Eigen::VectorXd x0 = m.getDoFs();
  const std::vector<double> f0 = m.sourceFrames();
  Eigen::VectorXd analytic(expectActive.size());
  for (size_t k = 0; k < expectActive.size(); ++k) analytic[k] = J.contactJacobianRows()[k].dot(d);
  auto fnAt = [&](double h) {
    m.setSourceFrames(f0);
    m.setDoFs(x0);
    m.setDesign(p + h * d);
    tightEquilibrium(m);
    m.updateSourceFrames();
    const std::vector<double> f = normalForces(m);
    Eigen::VectorXd out(expectActive.size());
    for (size_t k = 0; k < expectActive.size(); ++k) out[k] = f[expectActive[k]];
    return out;
  };
  const weft::test::FdResult r = weft::test::fdCheck(fnAt, analytic, 4e-3, 8);
  INFO(r.describe());
  CHECK(r.analytic > 0);
  CHECK(r.bestError <= 1e-5);
  CHECK(r.secondOrder);
  m.setSourceFrames(f0);
  m.setDoFs(x0);
  m.setDesign(p);
  tightEquilibrium(m);
}

TEST_CASE("contact Gauss-Newton product: sum w a a^T v over active crossings; the Hessian when residuals vanish",
          "[stage3]") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  const Eigen::VectorXd p = weft::test::perturbedCapDesign(sc, 29, 0.05);
  m.updateSourceFrames();
  const std::vector<double> fn = normalForces(m);
  const Eigen::VectorXd v = weft::test::randomUnitDirection((int)p.size(), 30);
  // J = w_c C only (every other term weighted 0), normal terms only
  inverse::Stage2Options o;
  o.restLengthWeight = 0;
  o.smoothingWeight = 0;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  J.elasticWeight() = 0;
  J.targetWeight() = 0;
  inverse::ContactWeights cw;
  cw.normal = 2;
  cw.tangential = 0;
  cw.thresholds.resize(fn.size());
  // first pass: rows of every interior crossing, to choose the residuals below
  for (size_t c = 0; c < fn.size(); ++c) cw.thresholds[c] = fn[c] - 1.0;
  const double wc = 5.0;
  J.setContact(std::make_shared<inverse::ContactObjective>(m, cw), wc);
  J.adjointGradient(m, nullptr, {});
  const std::vector<int> all = J.contactJacobianCrossings();
  const std::vector<Eigen::VectorXd> rowsAll = J.contactJacobianRows();
  REQUIRE(all.size() >= 3);
  // the residual r_k = f_n - eps: 1e-3 of the change of f_n over the largest step (h 2.5e-4) for the
  // active ones, so every term stays active over the finite differences and the dropped curvature
  // r_k d2f_n is negligible; the inactive ones stay inactive
  const double hMax = 2.5e-4;
  std::vector<int> active;
  for (size_t k = 0; k < all.size(); ++k) {
    const int c = all[k];
    const double change = std::abs(rowsAll[k].dot(v)) * hMax;
    if (k % 2 == 0 && change > 0) {
      cw.thresholds[c] = fn[c] - 2.0 * change;
      active.push_back(c);
    } else {
      cw.thresholds[c] = fn[c] + 1.0;
    }
  }
  for (size_t c = 0; c < fn.size(); ++c)
    if (m.network().crossings()[c].valence < 4) cw.thresholds[c] = fn[c] + 1.0;
  REQUIRE(active.size() >= 2);
  J.setContact(std::make_shared<inverse::ContactObjective>(m, cw), wc);
  const Eigen::VectorXd g0 = J.adjointGradient(m, nullptr, {});
  REQUIRE(J.contactJacobianCrossings() == active);
  const Eigen::VectorXd Hv = J.gaussNewtonProduct(v);
  REQUIRE(Hv.size() == p.size());
  Eigen::VectorXd expect = Eigen::VectorXd::Zero(p.size());
  for (size_t k = 0; k < active.size(); ++k) {
    const Eigen::VectorXd& a = J.contactJacobianRows()[k];
    expect += wc * cw.normal * a.dot(v) * a;
  }
  REQUIRE(Hv.norm() > 0);
  CHECK((Hv - expect).norm() <= 1e-12 * expect.norm());
  // without the contact rows the (zero-weighted) rest of the product vanishes
  J.contactGaussNewton() = false;
  J.adjointGradient(m, nullptr, {});
  CHECK(J.contactJacobianRows().empty());
  CHECK(J.gaussNewtonProduct(v).norm() <= 1e-12 * expect.norm());
  J.contactGaussNewton() = true;
  // against central differences of the exact adjoint gradient of J = w_c C
  const Eigen::VectorXd x0 = m.getDoFs();
  const std::vector<double> f0 = m.sourceFrames();
  auto gradAt = [&](double h) {
    m.setSourceFrames(f0);
    m.setDoFs(x0);
    m.setDesign(p + h * v);
    tightEquilibrium(m);
    return Eigen::VectorXd(J.adjointGradient(m, nullptr, {}));
  };
  const weft::test::FdResult r = weft::test::fdCheck(gradAt, Hv, hMax, 7);
  INFO(r.describe() << "; |g| " << g0.norm());
  CHECK(r.bestError <= 1e-2);  // measured 4.5e-3 (3.5e-2 with 8x the residual: the error is the dropped r d2f_n)
  m.setSourceFrames(f0);
  m.setDoFs(x0);
  m.setDesign(p);
  tightEquilibrium(m);
}

TEST_CASE("stage III lowers the total separation force and keeps the fit", "[stage3]") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  weft::test::runCapStage1(sc);
  inverse::Stage2Options s2;
  s2.attractionSchedule = {1e-5};
  s2.maxIterationsPerPhase = 20;
  inverse::runStage2(m, sc.surface, sc.targets, s2, {}, nullptr);
  // make the weave separate: a ribbon under tension (rest lengths 4% short) pulls away from the
  // ribbons lying on it where it passes under them; try the ribbons in turn
  inverse::SeparationSummary sep = inverse::separationForces(m);
  const Eigen::VectorXd pStage2 = m.getDesign();
  const Eigen::VectorXd xStage2 = m.getDoFs();
  const std::vector<double> fStage2 = m.sourceFrames();
  for (size_t rb = 0; rb < sc.net.ribbons().size() && sep.separating == 0; ++rb) {
    Eigen::VectorXd p = pStage2;
    for (int s : sc.net.ribbons()[rb].segments) p[m.restLengthIndex(s)] *= 0.96;
    m.setSourceFrames(fStage2);
    m.setDoFs(xStage2);
    m.setDesign(p);
    sim::solveEquilibrium(m, {});
    sep = inverse::separationForces(m);
  }
  INFO("separating " << sep.separating << ", total " << sep.total << ", max " << sep.max);
  REQUIRE(sep.separating > 0);
  const double fitBefore = centrelineFit(m, *sc.surface);
  const double diag = 2.0 * std::sqrt(3.0) * 0.35;  // a length scale of the cap
  inverse::Stage3Options s3;
  s3.maxIterations = 40;
  const int variant = GENERATE(0, 1, 2, 3);
  if (variant == 3) {
    // the constrained method with one evaluation (the infeasible start): a reported failure, the
    // design finite and the separation unchanged, nothing thrown
    s3.maxIterations = 1;
    s3.polishEvaluations = 0;
    auto r = inverse::runStage3(m, sc.surface, sc.targets, s3, {}, nullptr);
    INFO(r.stage.status);
    CHECK(!r.skipped);
    CHECK(!r.stage.converged);
    CHECK(r.stage.status.find("no feasible design found") != std::string::npos);
    CHECK(r.after.separating == r.before.separating);
    CHECK(std::isfinite(r.stage.objective));
    CHECK(m.getDoFs().allFinite());
    CHECK(m.getDesign().allFinite());
    return;
  }
  s3.method = variant == 0 ? inverse::Stage3Method::Constrained : inverse::Stage3Method::Penalty;
  s3.optimizer = variant == 1 ? inverse::DesignOptimizer::Lbfgs : inverse::DesignOptimizer::GaussNewton;
  INFO((variant == 0 ? "constrained" : variant == 1 ? "penalty, lbfgs" : "penalty, gauss-newton"));
  std::vector<double> J, Cv;
  auto r = inverse::runStage3(m, sc.surface, sc.targets, s3,
                              [&](const inverse::IterationRecord& it) {
                                CHECK(it.stage == "3");
                                J.push_back(it.objective);
                                Cv.push_back(it.contact);
                              },
                              nullptr);
  INFO(r.stage.status);
  INFO(r.stage.status << "; fit " << fitBefore << " -> " << centrelineFit(m, *sc.surface));
  CHECK(!r.skipped);
  REQUIRE(J.size() >= 2);
  CHECK(*std::min_element(J.begin(), J.end()) < J.front());
  if (variant == 0) {
    // the constrained method's subproblems: the stage-II objective plus the augmented Lagrangian
    // term, which is positive at the start (a crossing violates its constraint)
    CHECK(Cv.front() > 0);
    CHECK(r.after.separating == 0);
    CHECK(r.fitObjectiveAfter <= 1.5 * r.fitObjectiveBefore);
  } else {
    CHECK(Cv.front() > 0);
  }
  CHECK(r.before.total == Approx(sep.total).epsilon(1e-6));
  CHECK(r.after.total < r.before.total);
  CHECK(r.after.max <= r.before.max);
  const double fitAfter = centrelineFit(m, *sc.surface);
  INFO("fit " << fitBefore << " -> " << fitAfter);
  CHECK(fitAfter <= 1.5 * fitBefore + 0.002 * diag);
  CHECK(m.getDoFs().allFinite());
  CHECK(m.getDesign().allFinite());
}

TEST_CASE("stage III is skipped when no interior crossing separates", "[stage3]") {
  // a single grid cell on the sphere: four valence-2 crossings, none interior
  WeaveGraph g = weft::test::planarGridGraph(1, 0.35);
  for (auto& q : g.nodes) q = Eigen::Vector3d(q.x() - 0.175, q.y() - 0.175, 1.0).normalized();
  validateAndMergeGraph(g, "cell");
  RibbonNetwork net = RibbonNetwork::build(g);
  sim::WeaveMaterial mat;
  mat.width = 0.35 / 3;
  mat.thickness = 0.07 * mat.width;
  sim::WeaveModel m(net, 6, mat);
  auto surface = std::make_shared<SurfaceQuery>(makeIcosphere(3));
  sim::AttractionSettings att;
  att.weight = 1e-5;
  m.setTarget(surface, att);
  std::vector<Eigen::Vector3d> targets;
  for (auto& c : net.crossings()) targets.push_back(net.graph().nodes[c.node]);
  m.setCrossingTargets(targets);
  Eigen::VectorXd p0 = m.getDesign();
  for (int s = 0; s < m.numSegments(); ++s) p0[m.restKappaIndex(s, 2)] = 0.3;  // stressed, forces != 0
  m.setDesign(p0);
  sim::solveEquilibrium(m, {});
  double maxForce = 0;
  for (auto& f : m.crossingForces()) maxForce = std::max(maxForce, f.force.norm());
  REQUIRE(maxForce > 0);
  auto r = inverse::runStage3(m, surface, targets, {}, {}, nullptr);
  CHECK(r.skipped);
  CHECK(r.stage.status == "skipped: no separating crossings");
  CHECK(r.stage.iterations == 0);
  CHECK(r.before.separating == 0);
  CHECK(m.getDesign() == p0);
}

TEST_CASE("stage III: a stalled violation stops the augmented Lagrangian and names the crossings", "[stage3]") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  weft::test::runCapStage1(sc);
  inverse::Stage2Options s2;
  s2.attractionSchedule = {1e-5};
  s2.maxIterationsPerPhase = 20;
  inverse::runStage2(m, sc.surface, sc.targets, s2, {}, nullptr);
  inverse::SeparationSummary sep = inverse::separationForces(m);
  const Eigen::VectorXd pStage2 = m.getDesign();
  const Eigen::VectorXd xStage2 = m.getDoFs();
  const std::vector<double> fStage2 = m.sourceFrames();
  for (size_t rb = 0; rb < sc.net.ribbons().size() && sep.separating == 0; ++rb) {
    Eigen::VectorXd p = pStage2;
    for (int s : sc.net.ribbons()[rb].segments) p[m.restLengthIndex(s)] *= 0.96;
    m.setSourceFrames(fStage2);
    m.setDoFs(xStage2);
    m.setDesign(p);
    sim::solveEquilibrium(m, {});
    sep = inverse::separationForces(m);
  }
  REQUIRE(sep.separating > 0);
  const Eigen::VectorXd p0 = m.getDesign();
  const Eigen::VectorXd x0 = m.getDoFs();
  const std::vector<double> f0 = m.sourceFrames();
  auto run = [&](int stall) {
    m.setDesign(p0);
    m.setSourceFrames(f0);
    m.setDoFs(x0);
    inverse::Stage3Options s3;
    s3.maxIterations = 150;
    s3.polishEvaluations = 0;
    // an infeasible goal: every interior crossing pressed with 300x the median |f_n| (eps is 0 here)
    s3.marginFraction = 300;
    s3.stallSubproblems = stall;
    return inverse::runStage3(m, sc.surface, sc.targets, s3, {}, nullptr);
  };
  const inverse::Stage3Result on = run(4);
  const inverse::Stage3Result off = run(0);
  INFO("on: " << on.stage.status);
  INFO("off: " << off.stage.status);
  // measured: without the rule 12 subproblems, mu 3e3 -> 3e14, the violation stuck at 0.0181, 117
  // evaluations; with it stalled after 4 subproblems, 82 evaluations, crossings 5, 6, 9, 10 named
  CHECK(!off.stalled);
  CHECK(off.unclosable.empty());
  CHECK(on.stalled);
  CHECK(on.stage.status.find("stalled") != std::string::npos);
  CHECK(on.stage.status.find("not closable") != std::string::npos);
  REQUIRE(!on.unclosable.empty());
  REQUIRE(on.unclosable.size() == on.unclosableViolation.size());
  for (size_t k = 0; k < on.unclosable.size(); ++k) {
    CHECK(m.network().crossings()[on.unclosable[k]].valence == 4);
    CHECK(on.unclosableViolation[k] > 0.9 * on.margin);
  }
  CHECK(on.stage.iterations < off.stage.iterations);
  CHECK(!on.stage.converged);
  CHECK(std::isfinite(on.stage.objective));
  CHECK(m.getDesign().allFinite());
}

