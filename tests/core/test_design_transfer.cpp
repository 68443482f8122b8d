// Moving a design between resolutions (weft/sim/design_transfer.hpp) on the woven cap: rest
// lengths copied, total turning per segment kept exactly, a constant curvature density (circular
// arcs) transferred exactly, a smooth one to O(h^2); and through the pipeline, `--init` with a
// design of another resolution re-solves its equilibrium there (report.json transferred_from).
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>

#include "cap_scene.hpp"
#include "test_support.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/sim/design_transfer.hpp"

using namespace weft;
namespace fs = std::filesystem;

namespace {

// Arclength of rod vertex i from the segment's start (joint centre or free end), as the transfer.
std::vector<double> arclengths(const sim::WeaveModel& m, int s) {
  const std::vector<double> l = m.segmentRestLengths(s);
  std::vector<double> u(l.size() + 1, 0.0);
  for (size_t j = 0; j < l.size(); ++j) u[j + 1] = u[j] + l[j];
  if (m.segmentEndIsJoint(s, 0))
    for (double& v : u) v -= 0.5 * l[0];
  return u;
}

// Sets rest curvatures from a turning density k(s, u) (radians per length) at every vertex.
template <class F>
void setDensity(sim::WeaveModel& m, F k) {
  Eigen::VectorXd p = m.getDesign();
  for (int s = 0; s < m.numSegments(); ++s) {
    const std::vector<double> l = m.segmentRestLengths(s), u = arclengths(m, s);
    for (int i = 1; i < m.resolution(); ++i)
      p[m.restKappaIndex(s, i)] = 2 * std::tan(0.5 * k(s, u[i]) * 0.5 * (l[i - 1] + l[i]));
  }
  m.setDesign(p);
}

// Largest |phi_i / voronoi_i - k(s, u_i)| over the model's vertices.
template <class F>
double densityError(const sim::WeaveModel& m, F k) {
  double e = 0;
  for (int s = 0; s < m.numSegments(); ++s) {
    const std::vector<double> l = m.segmentRestLengths(s), u = arclengths(m, s);
    for (int i = 1; i < m.resolution(); ++i) {
      const double phi = 2 * std::atan(0.5 * m.getDesign()[m.restKappaIndex(s, i)]);
      e = std::max(e, std::abs(phi / (0.5 * (l[i - 1] + l[i])) - k(s, u[i])));
    }
  }
  return e;
}

double totalTurn(const sim::WeaveModel& m, int s) {
  double t = 0;
  for (int i = 1; i < m.resolution(); ++i) t += 2 * std::atan(0.5 * m.getDesign()[m.restKappaIndex(s, i)]);
  return t;
}

}  // namespace

TEST_CASE("design transfer: lengths copied, turning kept, circular arcs exact, smooth shapes O(h^2)") {
  test::CapScene coarse(8);
  sim::WeaveModel& mc = *coarse.model;
  // rest lengths changed from the straight state, so the map L -> edge lengths matters
  Eigen::VectorXd p = mc.getDesign();
  for (int s = 0; s < mc.numSegments(); ++s) p[mc.restLengthIndex(s)] *= 1.0 + 0.05 * std::sin(1.7 * s);
  mc.setDesign(p);

  SECTION("constant density per segment (circular arcs) is transferred exactly") {
    auto k = [](int s, double) { return 0.8 + 0.3 * std::cos(0.9 * s); };
    setDensity(mc, k);
    for (int m : {5, 13, 20}) {
      test::CapScene fine(m);
      const Eigen::VectorXd q = sim::transferDesign(mc, *fine.model);
      REQUIRE(q.size() == fine.model->numDesignDofs());
      fine.model->setDesign(q);
      for (int s = 0; s < mc.numSegments(); ++s) {
        CHECK(q[fine.model->restLengthIndex(s)] == mc.getDesign()[mc.restLengthIndex(s)]);
        CHECK(totalTurn(*fine.model, s) == Approx(totalTurn(mc, s)).margin(1e-13));
      }
      CHECK(densityError(*fine.model, k) < 1e-12);
    }
  }

  SECTION("a smooth density: the error of a transfer falls as h^2, total turning exact") {
    // density varying along the segment (u in joint-centre arclength, L ~ 0.35)
    auto k = [](int s, double u) { return 1.5 * std::sin(9.0 * u + s) + 0.4; };
    auto errorOf = [&](int from, int to) {
      test::CapScene a(from), b(to);
      Eigen::VectorXd pa = a.model->getDesign();
      for (int s = 0; s < a.model->numSegments(); ++s) pa[a.model->restLengthIndex(s)] = p[mc.restLengthIndex(s)];
      a.model->setDesign(pa);
      setDensity(*a.model, k);
      const Eigen::VectorXd q = sim::transferDesign(*a.model, *b.model);
      b.model->setDesign(q);
      for (int s = 0; s < a.model->numSegments(); ++s)
        REQUIRE(totalTurn(*b.model, s) == Approx(totalTurn(*a.model, s)).margin(1e-12));
      return densityError(*b.model, k);
    };
    const double e1 = errorOf(8, 12), e2 = errorOf(16, 24), e3 = errorOf(32, 48);
    INFO("density error 8->12 " << e1 << ", 16->24 " << e2 << ", 32->48 " << e3);
    CHECK(e1 > 0);
    CHECK(e1 < 0.2 * 1.5);       // a few percent of the density's amplitude at 8 edges
    CHECK(e2 < 0.33 * e1);       // O(h^2): 0.25x
    CHECK(e3 < 0.33 * e2);
    // the same resolution is the identity
    test::CapScene same(8);
    CHECK((sim::transferDesign(mc, *same.model) - mc.getDesign()).norm() == 0.0);
  }

  SECTION("different networks are refused") {
    WeaveGraph g = test::planarGridGraph(4, 0.3);
    validateAndMergeGraph(g, "grid");
    RibbonNetwork other = RibbonNetwork::build(g);
    sim::WeaveMaterial mat;
    mat.width = 0.1;
    mat.thickness = 0.007;
    sim::WeaveModel mo(other, 8, mat);
    REQUIRE(mo.numSegments() != mc.numSegments());
    CHECK_THROWS_AS(sim::transferDesign(mc, mo), std::invalid_argument);
  }
}

TEST_CASE("design: --init with a design of another resolution transfers it and re-solves the equilibrium") {
  auto dir = test::tempDir("transfer");
  test::writeCapInputs(dir);
  DesignOptions o;
  o.targetPath = (dir / "target.obj").string();
  o.graphPath = (dir / "graph.obj").string();
  o.resolution = 6;
  o.stages = {"1"};
  o.checkpointPath = (dir / "coarse.json").string();
  DesignRun coarse = runDesign(o, nullptr);
  REQUIRE(coarse.stage1.ran);
  const double fitCoarse = coarse.design.metrics["sim_fit"];

  // the same design checked at resolution 12: no stage runs, the equilibrium is re-solved there
  DesignOptions v = o;
  v.checkpointPath.clear();
  v.resolution = 12;
  v.stages = {"none"};
  v.initDesign = (dir / "coarse.json").string();
  DesignRun fine = runDesign(v, nullptr);
  CHECK(!fine.stage1.ran);
  CHECK(!fine.stage2.ran);
  CHECK(fine.initResolution == 6);
  CHECK(fine.equilibriumConverged);
  CHECK(fine.design.resolution == 12);
  CHECK((int)fine.design.p.size() == 12 * (int)coarse.design.p.size() / 6);
  const double fitFine = fine.design.metrics["sim_fit"];
  INFO("sim_fit at resolution 6: " << fitCoarse << ", the same design at 12: " << fitFine);
  CHECK(std::isfinite(fitFine));
  // the same ribbons, woven at another resolution: the fit changes by the discretisation only
  CHECK(fitFine < 1.5 * fitCoarse);
  CHECK(fitFine > fitCoarse / 1.5);
  auto rep = designReportJson(fine);
  REQUIRE(rep.contains("transferred_from"));
  CHECK(rep["transferred_from"]["resolution"] == 6);
  CHECK(rep["transferred_from"]["equilibrium_converged"] == true);
  // the segments' rest lengths (joint centre to joint centre) are those of the coarse design
  const int S = (int)coarse.design.p.size() / 6;
  for (int sg = 0; sg < S; ++sg) CHECK(fine.design.p[11 * S + sg] == coarse.design.p[5 * S + sg]);

  // and stage II can continue from it at the new resolution
  v.stages = {"2"};
  v.stage2MaxIterationsPerPhase = 3;
  DesignRun refined = runDesign(v, nullptr);
  CHECK(refined.stage2.ran);
  CHECK(std::isfinite(refined.design.metrics["sim_fit"]));
  CHECK(refined.initResolution == 6);
}
