// Inverse design: the stage-II adjoint gradient against central differences of J(x*(p)), and
// stages I and II decreasing their objectives on a small woven cap.
#include <catch2/catch.hpp>
#include <algorithm>
#include <random>

#include "cap_scene.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"
#include "test_sim_fd.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/inverse/regularization.hpp"
#include "weft/inverse/stages.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/sim/weave_model.hpp"
#include "weft/surface_query.hpp"

using namespace weft;
using weft::test::CapScene;
using weft::test::perturbedCapDesign;
using weft::test::tightEquilibrium;

TEST_CASE("smoothing regulariser: gradient and Hessian are exact") {
  CapScene sc(6);
  inverse::DesignRegularization reg(*sc.model, true);
  REQUIRE(reg.resolutionScale() == Approx(std::pow(6.0 / 20, 3)));
  std::mt19937 rng(3);
  std::normal_distribution<double> N01;
  Eigen::VectorXd p(reg.numDesignDofs());
  for (int i = 0; i < p.size(); ++i) p[i] = N01(rng);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(p.size());
  reg.smoothingGradient(p, g, 1.0);
  REQUIRE(g.norm() > 0);
  Eigen::VectorXd d(p.size());
  for (int i = 0; i < d.size(); ++i) d[i] = N01(rng);
  const double h = 1e-4;
  double fd = (reg.smoothing(p + h * d) - reg.smoothing(p - h * d)) / (2 * h);
  CHECK(std::abs(fd - g.dot(d)) <= 1e-8 * std::abs(g.dot(d)));  // quadratic: exact up to rounding
  std::vector<Eigen::Triplet<double>> t;
  reg.smoothingHessianTriplets(t, 1.0, 0);
  Eigen::SparseMatrix<double> H(p.size(), p.size());
  H.setFromTriplets(t.begin(), t.end());
  Eigen::VectorXd Hd = H.selfadjointView<Eigen::Upper>() * d;
  Eigen::VectorXd g2 = Eigen::VectorXd::Zero(p.size());
  reg.smoothingGradient(p + d, g2, 1.0);
  CHECK((g2 - g - Hd).norm() <= 1e-10 * Hd.norm());
  // pairs: (n-2) per segment + one per continuing crossing pass
  int continuing = 0;
  for (auto& c : sc.net.crossings())
    for (int X = 0; X < 2; ++X) continuing += c.incoming[X] >= 0 && c.outgoing[X] >= 0;
  CHECK(reg.smoothingPairs().size() == size_t(4 * sc.model->numSegments() + continuing));
}

TEST_CASE("smoothing regulariser: one functional at every resolution") {
  // A smooth curvature density k(s) = c cos(2 pi s / L) on every segment (flat at the segment
  // ends, so the pairs across crossings and the missing end intervals add only O(h^2)), sampled at
  // n edges (kb_i = k(s_i) h): the scaled sum converges to c' int k'^2 ds, the bare sum falls as
  // h^3, so without the (n/20)^3 scale a coarse design was smoothed far harder than a fine one.
  auto smoothingAt = [](int n, double* bare) {
    CapScene sc(n);
    inverse::DesignRegularization reg(*sc.model, true);
    Eigen::VectorXd p = sc.model->getDesign();
    for (int s = 0; s < sc.model->numSegments(); ++s) {
      const double L = p[sc.model->restLengthIndex(s)], h = L / n;
      for (int i = 1; i <= n - 1; ++i) p[sc.model->restKappaIndex(s, i)] = 0.8 * std::cos(2 * M_PI * i / n) * h;
    }
    *bare = reg.smoothing(p) / reg.resolutionScale();
    return reg.smoothing(p);
  };
  double b10, b20, b40;
  const double s10 = smoothingAt(10, &b10), s20 = smoothingAt(20, &b20), s40 = smoothingAt(40, &b40);
  REQUIRE(s40 > 0);
  INFO("scaled " << s10 << " " << s20 << " " << s40 << ", bare " << b10 << " " << b20 << " " << b40);
  CHECK(b20 == Approx(s20).epsilon(1e-14));          // the authors' weights at 20 edges
  CHECK(std::abs(s20 - s40) < 0.05 * s40);           // resolution-independent
  CHECK(std::abs(s10 - s40) > 2 * std::abs(s20 - s40));  // and converging
  CHECK(b10 > 5 * b20);                                 // the bare sum is not
}

TEST_CASE("stage II adjoint gradient matches central differences of J(x*(p)), error O(h^2)") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  // a non-trivial design: random rest curvatures and lengths around the straight state
  const Eigen::VectorXd p = perturbedCapDesign(sc, 7);
  inverse::Stage2Options o;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  const Eigen::VectorXd x0 = m.getDoFs();
  Eigen::VectorXd g = J.adjointGradient(m, nullptr, {});
  REQUIRE(g.allFinite());
  REQUIRE(g.norm() > 1e-8);
  const Eigen::VectorXd d = weft::test::randomUnitDirection(p.size(), 8);
  const double exact = g.dot(d);
  REQUIRE(std::abs(exact) > 1e-10);
  auto Jat = [&](double h) {
    m.setDoFs(x0);
    m.setDesign(p + h * d);
    tightEquilibrium(m);
    return J.evaluate(m, nullptr, nullptr).total();
  };
  const std::vector<double> err = weft::test::centralDifferenceErrors(Jat, exact);
  const double best = *std::min_element(err.begin(), err.end());
  INFO("relative errors: " << weft::test::joined(err));
  CHECK(best <= 1e-6);
  // second order: halving h divides the truncation error by about 4 (first pair, well above noise)
  CHECK(err[1] < 0.35 * err[0]);
  CHECK(err[2] < 0.35 * err[1]);
}

TEST_CASE("stage I converges and lowers its objective; stage II lowers J") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  inverse::initializeDesignFromSurface(m, *sc.surface);
  m.setAttractionWeight(1e-5);
  std::vector<double> values;
  inverse::Stage1Options s1;
  s1.restLengthWeight = 0.1;
  s1.smoothingWeight = 10;
  auto r1 = inverse::runStage1(m, s1, [&](const inverse::IterationRecord& r) { values.push_back(r.objective); }, nullptr);
  CHECK(r1.converged);
  REQUIRE(values.size() >= 2);
  CHECK(values.back() < values.front());
  for (size_t k = 1; k < values.size(); ++k) CHECK(values[k] <= values[k - 1] + 1e-12);
  CHECK(m.getDoFs().allFinite());
  CHECK(m.getDesign().allFinite());

  sim::solveEquilibrium(m, {});
  inverse::Stage2Options s2;
  s2.attractionSchedule = {1e-5};
  s2.maxIterationsPerPhase = 15;
  std::vector<double> J;
  auto r2 = inverse::runStage2(m, sc.surface, sc.targets, s2, [&](const inverse::IterationRecord& r) { J.push_back(r.objective); }, nullptr);
  REQUIRE(J.size() >= 2);
  CHECK(*std::min_element(J.begin(), J.end()) < J.front());
  CHECK(std::isfinite(r2.objective));
  CHECK(m.getDoFs().allFinite());
}


TEST_CASE("Gauss-Newton product: exact Hessian of E(x*(p), p) + S(p) without the target term, O(h^2)") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  const Eigen::VectorXd p = perturbedCapDesign(sc, 11);
  inverse::Stage2Options o;
  o.targetWeight = 0;  // the Gauss-Newton product is then the exact Hessian of J
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  const Eigen::VectorXd x0 = m.getDoFs();
  const std::vector<double> f0 = m.sourceFrames();
  const Eigen::VectorXd g0 = J.adjointGradient(m, nullptr, {});
  const Eigen::VectorXd d = weft::test::randomUnitDirection(p.size(), 5);
  const Eigen::VectorXd Hd = J.gaussNewtonProduct(d);
  REQUIRE(Hd.size() == p.size());
  REQUIRE(Hd.norm() > 1e-8);
  auto gradAt = [&](double h) {
    m.setSourceFrames(f0);
    m.setDoFs(x0);
    m.setDesign(p + h * d);
    tightEquilibrium(m);
    return Eigen::VectorXd(J.adjointGradient(m, nullptr, {}));
  };
  const weft::test::FdResult fd = weft::test::fdCheck(gradAt, Hd, 4e-3, 7);
  INFO(fd.describe());
  CHECK(fd.bestError <= 1e-6);
  CHECK(fd.secondOrder);
}

TEST_CASE("Gauss-Newton product: the state sensitivity -H^-1 E_xp v matches central differences of x*(p)") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  const Eigen::VectorXd p = perturbedCapDesign(sc, 13);
  inverse::Stage2Options o;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o);
  const std::vector<double> f0 = m.sourceFrames();
  J.adjointGradient(m, nullptr, {});  // factorises H at this equilibrium
  const Eigen::VectorXd x0 = m.getDoFs();
  const Eigen::VectorXd d = weft::test::randomUnitDirection(p.size(), 9);
  const Eigen::VectorXd dx = J.predictStateChange(d);
  REQUIRE(dx.size() == x0.size());
  REQUIRE(dx.norm() > 1e-8);
  // positions only: the equilibrium solve re-centres the frames, which re-parametrises the angles
  std::vector<int> pos;
  for (int s = 0; s < m.numSegments(); ++s)
    for (int v = 0; v <= m.resolution(); ++v)
      if (m.vertexDof(s, v) >= 0)
        for (int k = 0; k < 3; ++k) pos.push_back(m.vertexDof(s, v) + k);
  for (int c = 0; c < m.numCrossings(); ++c)
    for (int k = 0; k < 3; ++k) pos.push_back(m.crossingDofOffset(c) + k);
  auto restrict = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd out(pos.size());
    for (size_t i = 0; i < pos.size(); ++i) out[i] = x[pos[i]];
    return out;
  };
  const Eigen::VectorXd dxPos = restrict(dx);
  REQUIRE(dxPos.norm() > 1e-8);
  auto xAt = [&](double h) {
    m.setSourceFrames(f0);
    m.setDoFs(x0);
    m.setDesign(p + h * d);
    tightEquilibrium(m);
    return restrict(m.getDoFs());
  };
  const weft::test::FdResult fd = weft::test::fdCheck(xAt, dxPos, 4e-3, 8);
  INFO(fd.describe());
  CHECK(fd.bestError <= 1e-6);
  CHECK(fd.secondOrder);
}

TEST_CASE("Gauss-Newton product: the target term's Hessian in x matches central differences of its gradient") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  perturbedCapDesign(sc, 17);
  inverse::Stage2Options o, o0;
  o0.targetWeight = 0;
  inverse::DesignObjective J(m, sc.surface, sc.targets, o), J0(m, sc.surface, sc.targets, o0);
  J.adjointGradient(m, nullptr, {});
  const Eigen::VectorXd x0 = m.getDoFs();
  // the target term's x-gradient: J's minus the same objective without it
  auto gT = [&](const Eigen::VectorXd& x) {
    m.setDoFs(x);
    Eigen::VectorXd g, g0;
    J.evaluate(m, &g, nullptr);
    J0.evaluate(m, &g0, nullptr);
    return Eigen::VectorXd(g - g0);
  };
  std::mt19937 rng(21);
  std::normal_distribution<double> N01;
  Eigen::VectorXd u = Eigen::VectorXd::Zero(x0.size());
  for (int s = 0; s < m.numSegments(); ++s)
    for (int v = 0; v <= m.resolution(); ++v)
      if (m.vertexDof(s, v) >= 0)
        for (int k = 0; k < 3; ++k) u[m.vertexDof(s, v) + k] = N01(rng);
  for (int c = 0; c < m.numCrossings(); ++c)
    for (int k = 0; k < 3; ++k) u[m.crossingDofOffset(c) + k] = N01(rng);
  u /= u.norm();
  const Eigen::VectorXd Hu = J.targetHessianProduct(u);
  REQUIRE(Hu.norm() > 1e-8);
  // the distance to a triangle mesh is piecewise smooth: small steps keep each closest point on its
  // feature (face, edge or vertex), where W is exact; the FD is then exact up to rounding
  const double h = 1e-7;
  const double err = ((gT(x0 + h * u) - gT(x0 - h * u)) / (2 * h) - Hu).norm() / Hu.norm();
  INFO("relative error " << err);
  CHECK(err <= 1e-5);
}

TEST_CASE("stage II Gauss-Newton trust region: converges, reaches L-BFGS's objective in fewer evaluations") {
  // the same stage-I start for both optimisers
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  REQUIRE(weft::test::runCapStage1(sc).converged);
  const sim::WeaveModel start = m;
  auto run = [&](inverse::DesignOptimizer opt, int evaluations, std::vector<double>& J) {
    m = start;
    inverse::Stage2Options s2;
    s2.optimizer = opt;
    s2.attractionSchedule = {0.0316, 1e-5};
    s2.maxIterationsPerPhase = evaluations;
    return inverse::runStage2(m, sc.surface, sc.targets, s2,
                              [&](const inverse::IterationRecord& r) { J.push_back(r.objective); }, nullptr);
  };
  std::vector<double> jg, jl;
  auto rg = run(inverse::DesignOptimizer::GaussNewton, 100, jg);
  const double finalG = rg.objective;
  const int evalG = rg.iterations;
  INFO("Gauss-Newton: " << rg.status << ", J " << finalG);
  CHECK(rg.converged);
  CHECK(rg.status.find("gauss-newton") != std::string::npos);
  CHECK(std::isfinite(finalG));
  CHECK(m.getDoFs().allFinite());
  REQUIRE(jg.size() >= 2);
  CHECK(finalG < jg.front());
  auto rl = run(inverse::DesignOptimizer::Lbfgs, evalG, jl);
  INFO("L-BFGS with as many evaluations: " << rl.status << ", J " << rl.objective);
  // with the same number of equilibrium solves L-BFGS is not better (measured: it is worse)
  CHECK(finalG <= rl.objective * (1 + 1e-6));
}

TEST_CASE("stage II target term: feature weighting as the authors' (listed and valence-2 crossings x m)") {
  // 4x4 planar grid: 4 corner crossings of valence 2, 8 of valence 3, 4 interior of valence 4
  RibbonNetwork net = RibbonNetwork::build(weft::test::planarGridGraph(3, 0.35), "grid");
  sim::WeaveMaterial mat;
  mat.width = 0.35 / 3;
  mat.thickness = 0.07 * mat.width;
  sim::WeaveModel m(net, 5, mat);
  const int J = m.numCrossings();
  int corner = -1, interior = -1, nV2 = 0;
  for (int c = 0; c < J; ++c) {
    if (net.crossings()[c].valence == 2) { ++nV2; corner = c; }
    if (net.crossings()[c].valence == 4 && interior < 0) interior = c;
  }
  REQUIRE(nV2 == 4);
  REQUIRE(interior >= 0);
  int listed = -1, other = -1;  // another interior crossing is the listed feature
  for (int c = 0; c < J; ++c)
    if (net.crossings()[c].valence == 4 && c != interior) { listed = c; break; }
  REQUIRE(listed >= 0);
  for (int c = 0; c < J; ++c)
    if (net.crossings()[c].valence == 3) { other = c; break; }
  inverse::Stage2Options o;
  o.jointWeight = 0.01;
  o.featureMultiplier = 100;
  o.featureCrossings = {listed};
  const Eigen::Vector3d d(0.01, -0.02, 0.005);
  auto targetTerm = [&](int displaced) {
    std::vector<Eigen::Vector3d> targets;
    for (int c = 0; c < J; ++c) targets.push_back(m.crossingPosition(c) + (c == displaced ? d : Eigen::Vector3d::Zero()));
    inverse::DesignObjective obj(m, nullptr, targets, o);  // no surface: the crossing term alone
    return obj.evaluate(m, nullptr, nullptr).target / (o.targetWeight / (obj.l0() * obj.l0()));
  };
  const int nF = nV2 + 1;
  const double denom = 3.0 * (nF * 100.0 + (J - nF));
  CHECK(targetTerm(corner) == Approx(0.5 * 0.01 * 100 / denom * d.squaredNorm()).epsilon(1e-12));
  CHECK(targetTerm(listed) == Approx(0.5 * 0.01 * 100 / denom * d.squaredNorm()).epsilon(1e-12));
  CHECK(targetTerm(other) == Approx(0.5 * 0.01 / denom * d.squaredNorm()).epsilon(1e-12));
  // without feature weighting every crossing weighs the same and the corners are not special
  o.featureMultiplier = 1;
  o.featureCrossings.clear();
  CHECK(targetTerm(corner) == Approx(0.5 * 0.01 / (3.0 * J) * d.squaredNorm()).epsilon(1e-12));
}

TEST_CASE("stage II Gauss-Newton: trials whose equilibrium leaves the predicted branch are rejected") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  REQUIRE(weft::test::runCapStage1(sc).converged);
  const sim::WeaveModel start = m;
  const double width = m.material().width;
  struct Outcome {
    inverse::StageResult result;
    std::vector<double> deviation, objective;
  };
  auto run = [&](double maxDeviation) {
    m = start;
    inverse::Stage2Options s2;
    s2.attractionSchedule = {0.0316, 1e-5};
    s2.maxIterationsPerPhase = 40;
    s2.maxStateDeviation = maxDeviation;
    Outcome out;
    out.result = inverse::runStage2(m, sc.surface, sc.targets, s2,
                                    [&](const inverse::IterationRecord& r) {
                                      if (r.stateDeviation >= 0) out.deviation.push_back(r.stateDeviation);
                                      out.objective.push_back(r.objective);
                                    },
                                    nullptr);
    return out;
  };
  // without the test: the deviations it would see (each trial's equilibrium vs its linear prediction)
  const Outcome free = run(0);
  REQUIRE(free.deviation.size() >= 3);
  const double largest = *std::max_element(free.deviation.begin(), free.deviation.end());
  REQUIRE(largest > 0);
  CHECK(free.result.status.find("off the predicted branch") == std::string::npos);
  // a limit below the largest deviation: those trials are rejected, the run still ends finite and
  // below its start, and it reports the rejections
  const Outcome limited = run(0.5 * largest / width);
  INFO("free: " << free.result.status << " J " << free.result.objective << "; limited: " << limited.result.status
                << " J " << limited.result.objective << "; largest deviation " << largest);
  CHECK(limited.result.status.find("off the predicted branch") != std::string::npos);
  CHECK(std::isfinite(limited.result.objective));
  CHECK(m.getDoFs().allFinite());
  REQUIRE(!limited.objective.empty());
  CHECK(limited.result.objective < limited.objective.front());
}

TEST_CASE("stage II Gauss-Newton: intermediate phases stop at the gradient reduction, the last runs to convergence") {
  CapScene sc(6);
  sim::WeaveModel& m = *sc.model;
  REQUIRE(weft::test::runCapStage1(sc).converged);
  const sim::WeaveModel start = m;
  struct Outcome {
    inverse::StageResult result;
    int phase1 = 0, phase2 = 0;
  };
  auto run = [&](double reduction) {
    m = start;
    inverse::Stage2Options s2;
    s2.attractionSchedule = {0.0316, 1e-5};
    s2.maxIterationsPerPhase = 100;
    s2.intermediatePhaseGradientReduction = reduction;
    Outcome out;
    out.result = inverse::runStage2(m, sc.surface, sc.targets, s2,
                                    [&](const inverse::IterationRecord& r) { ++(r.phase == "1" ? out.phase1 : out.phase2); },
                                    nullptr);
    return out;
  };
  const Outcome tight = run(1e-12), loose = run(1e-2);
  INFO("phase-1 evaluations: tight " << tight.phase1 << ", loose " << loose.phase1 << "; J " << tight.result.objective
                                     << " vs " << loose.result.objective);
  CHECK(tight.result.converged);
  CHECK(loose.result.converged);
  CHECK(loose.phase1 < tight.phase1);
  CHECK(loose.phase2 > 0);
  // the last phase still converges: the final objective hardly depends on how far phase 1 went
  CHECK(loose.result.objective == Approx(tight.result.objective).epsilon(1e-3));
}

TEST_CASE("stage I: the metric switches to the Hessian diagonal when the mass metric freezes the design", "[stage1]") {
  // A rough start (rest curvatures with +-0.4 noise, like the bunny's geodesic initialisation
  // near its ears): the shift an indefinite x block needs, in the mass metric, freezes p.
  auto run = [](inverse::Stage1Options::Metric metric, double noise, double& F, Eigen::VectorXd& p, std::string& status) {
    CapScene sc(6);
    sim::WeaveModel& m = *sc.model;
    inverse::initializeDesignFromSurface(m, *sc.surface);
    Eigen::VectorXd p0 = m.getDesign();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-noise, noise);
    for (int s = 0; s < m.numSegments(); ++s)
      for (int k = 1; k < m.resolution(); ++k) p0[m.restKappaIndex(s, k)] += u(rng);
    m.setDesign(p0);
    m.setAttractionWeight(1e-5);
    inverse::Stage1Options s1;
    s1.metric = metric;
    // the cap's stalls are shorter than a large model's (the bunny at resolution 8: damping > 1000
    // for 49 consecutive iterations; this start: 6, then cycles of ~3)
    s1.frozenDesignIterations = 3;
    auto r = inverse::runStage1(m, s1, {}, nullptr);
    F = r.objective;
    p = m.getDesign();
    status = r.status;
    INFO(r.status);
    CHECK(r.converged);
    return r.iterations;
  };
  using M = inverse::Stage1Options::Metric;
  double fd = 0, fm = 0, fa = 0;
  Eigen::VectorXd pd, pm, pa;
  std::string sd, sm, sa;
  const int itD = run(M::HessianDiagonal, 0.4, fd, pd, sd);
  const int itM = run(M::Mass, 0.4, fm, pm, sm);
  const int itA = run(M::Auto, 0.4, fa, pa, sa);
  INFO("iterations: diagonal " << itD << ", mass " << itM << ", auto " << itA << " (" << sa << "); F " << fd << ", "
       << fm << ", " << fa << "; max |dp| " << (pd - pm).lpNorm<Eigen::Infinity>());
  // measured: 28 (diagonal), 111 (mass), 22 (auto, switched at iteration 3) iterations, the same
  // minimum (|dp| 2e-8)
  CHECK(2 * itD < itM);
  CHECK(fd <= fm * (1 + 1e-8));
  CHECK((pd - pm).lpNorm<Eigen::Infinity>() < 1e-5);
  CHECK(sa.find("metric: Hessian diagonal") != std::string::npos);
  CHECK(2 * itA < itM);
  CHECK(fa <= fm * (1 + 1e-8));
  CHECK((pa - pm).lpNorm<Eigen::Infinity>() < 1e-5);
  // a start that does not stall keeps the mass metric, bit for bit
  const int itM0 = run(M::Mass, 0.0, fm, pm, sm);
  const int itA0 = run(M::Auto, 0.0, fa, pa, sa);
  CHECK(sa.find("metric") == std::string::npos);
  CHECK(itA0 == itM0);
  CHECK(fa == fm);
  CHECK((pa - pm).lpNorm<Eigen::Infinity>() == 0);
}
