// Resolution from accuracy (weft/resolution.hpp): the a-priori sag model is exact on circles, falls
// as 1/n^2, the chooser returns the lowest resolution meeting the accuracy, and the pipeline uses it.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>

#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/resolution.hpp"

using namespace weft;
namespace fs = std::filesystem;

namespace {
double nodeDiagonal(const WeaveGraph& g) {
  Eigen::Vector3d lo = g.nodes[0], hi = g.nodes[0];
  for (auto& p : g.nodes) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}
}  // namespace

TEST_CASE("resolution: predicted sag on a torus grid equals the circle formula and falls as 1/n^2") {
  const int m = 12;
  const double R = 2.0, r = 0.8;
  WeaveGraph g = weft::test::torusGridGraph(m, R, r);
  validateAndMergeGraph(g, "torus");
  RibbonNetwork net = RibbonNetwork::build(g, "torus");
  // The widest ring (radius R + r) has the largest kappa L^2 = rho (2 sin(pi/m))^2.
  const double diag = nodeDiagonal(g);
  for (int n : {5, 8, 20}) {
    const double h = 2 * (R + r) * std::sin(M_PI / m) / n;
    const double expected = (1.0 / (R + r)) * h * h / 8.0 / diag;
    CHECK(predictedDiscretisationError(net, n) == Approx(expected).epsilon(1e-10));
  }
  CHECK(predictedDiscretisationError(net, 5) / predictedDiscretisationError(net, 10) == Approx(4.0).epsilon(1e-12));
}

TEST_CASE("resolution: the twist error is zero along lines of curvature, (w/2) tau_g h on helices") {
  // torus grid: meridians and parallels are lines of curvature (tau_g = 0)
  {
    WeaveGraph g = weft::test::torusGridGraph(12, 2.0, 0.8);
    validateAndMergeGraph(g, "torus");
    RibbonNetwork net = RibbonNetwork::build(g, "torus");
    const PredictedError e = predictDiscretisationError(net, 8, 0.2);
    CHECK(e.twist < 1e-12);
    CHECK(e.sag == Approx(predictedDiscretisationError(net, 8)).epsilon(1e-12));  // width 0: sag only
  }
  // 45-degree helices on a cylinder of radius r: tau_g = 1 / (2 r), a segment of arc length
  // r D sqrt(2) (D = the angular step) turns the normal by D / sqrt(2) about its tangent
  const int M = 32, K = 9;
  const double r = 1.0, D = 2 * M_PI / M;
  WeaveGraph g;
  std::vector<int> id(M * K, -1);
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < K; ++j)
      if ((i + j) % 2 == 0) {
        id[i * K + j] = (int)g.nodes.size();
        g.nodes.emplace_back(r * std::cos(i * D), r * std::sin(i * D), j * r * D);
      }
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < K; ++j) {
      if (id[i * K + j] < 0) continue;
      const int i1 = (i + 1) % M;
      if (j + 1 < K) g.edges.push_back({id[i * K + j], id[i1 * K + j + 1]});
      if (j >= 1) g.edges.push_back({id[i * K + j], id[i1 * K + j - 1]});
    }
  validateAndMergeGraph(g, "helices");
  RibbonNetwork net = RibbonNetwork::build(g, "helices");
  const double w = 0.05, diag = nodeDiagonal(g);
  const double analytic = kTwistErrorCalibration * 0.5 * w * (D / std::sqrt(2.0)) / diag;  // x n
  for (int n : {5, 10, 20}) {
    const PredictedError e = predictDiscretisationError(net, n, w);
    CHECK(e.twist * n == Approx(analytic).epsilon(0.01));
    CHECK(e.total() == Approx(e.sag + e.twist).epsilon(1e-15));
  }
  // linear in the width and in h = L / n
  CHECK(predictDiscretisationError(net, 7, 2 * w).twist == Approx(2 * predictDiscretisationError(net, 7, w).twist).epsilon(1e-12));
  CHECK(predictDiscretisationError(net, 5, w).twist == Approx(2 * predictDiscretisationError(net, 10, w).twist).epsilon(1e-12));
  // the chooser accounts for it: a width that makes the twist dominate needs a finer resolution
  const ResolutionChoice narrow = chooseResolution(net, 1e-3, 5, 40, 0.0);
  const ResolutionChoice wide = chooseResolution(net, 1e-3, 5, 40, 0.5);
  CHECK(wide.resolution > narrow.resolution);
  CHECK(wide.predictedTwist > 0);
  CHECK(wide.predictedError <= 1e-3);
}

TEST_CASE("resolution: a planar grid has no curvature, a design ring's sag matches the circle") {
  WeaveGraph g = weft::test::planarGridGraph(3, 1.0);
  for (auto& p : g.nodes) p.z() = 0;
  validateAndMergeGraph(g, "grid");
  RibbonNetwork net = RibbonNetwork::build(g, "grid");
  CHECK(predictedDiscretisationError(net, 5) == 0.0);
  ResolutionChoice c = chooseResolution(net, 1e-6);
  CHECK(c.resolution == 5);
  CHECK(c.met);

  Design d;
  DesignRibbon rib;
  const int n = 24;
  const double R = 3.0;
  for (int i = 0; i <= n; ++i) rib.points.emplace_back(R * std::cos(2 * M_PI * i / n), R * std::sin(2 * M_PI * i / n), 0);
  d.ribbons.push_back(rib);
  const double h = 2 * R * std::sin(M_PI / n);
  const double diag = 2 * R * std::sqrt(2.0);  // n divisible by 4: the bbox is the square [-R, R]^2
  CHECK(designDiscretisationError(d) == Approx(h * h / (8 * R) / diag).epsilon(1e-9));
}

TEST_CASE("resolution: the chooser returns the lowest resolution meeting the accuracy") {
  WeaveGraph g = weft::test::torusGridGraph(8, 2.0, 0.8);
  validateAndMergeGraph(g, "torus");
  RibbonNetwork net = RibbonNetwork::build(g, "torus");
  const double e10 = predictedDiscretisationError(net, 10);
  ResolutionChoice c = chooseResolution(net, e10 * 1.0000001);
  CHECK(c.resolution == 10);
  CHECK(c.met);
  CHECK(c.predictedError <= c.accuracy);
  CHECK(predictedDiscretisationError(net, 9) > c.accuracy);
  // unreachable accuracy: the upper limit, reported as not met
  ResolutionChoice u = chooseResolution(net, 1e-12, 5, 12);
  CHECK(u.resolution == 12);
  CHECK_FALSE(u.met);
  CHECK_THROWS(chooseResolution(net, 0.0));
  CHECK_THROWS(chooseResolution(net, 1e-3, 4, 20));
}

TEST_CASE("resolution: the design pipeline takes its resolution from --accuracy and reports it") {
  fs::path dir = weft::test::tempDir("resolution_pipeline");
  WeaveGraph g = weft::test::planarGridGraph(3, 0.35);
  for (auto& p : g.nodes) p = Eigen::Vector3d(p.x() - 0.525, p.y() - 0.525, 1.0).normalized();
  validateAndMergeGraph(g, "cap");
  writeGraphObj(g, (dir / "graph.obj").string());
  writeSurfaceObj(makeIcosphere(3), (dir / "target.obj").string());
  DesignOptions o;
  o.targetPath = (dir / "target.obj").string();
  o.graphPath = (dir / "graph.obj").string();
  o.stages = {"none"};
  RibbonNetwork net = RibbonNetwork::build(g, "cap");
  o.width = 0.05;  // the chooser's twist term uses the ribbon width
  const double e7 = predictedDiscretisationError(net, 7, o.width);
  REQUIRE(e7 > predictedDiscretisationError(net, 7));
  o.accuracy = e7 * 1.0000001;
  DesignRun run = runDesign(o, nullptr);
  CHECK(run.design.resolution == 7);
  nlohmann::json rep = designReportJson(run);
  CHECK(rep.at("resolution").get<int>() == 7);
  CHECK(rep.at("resolution_choice").at("met").get<bool>());
  CHECK(rep.at("resolution_choice").at("predicted_twist").get<double>() > 0);
  CHECK(rep.at("discretisation_error").get<double>() >= 0);
  o.accuracy = -1;
  CHECK_THROWS_AS(runDesign(o, nullptr), InputError);
}
