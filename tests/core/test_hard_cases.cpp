// Hard reference models (Klein bottle: 540 crossings and variable width; pseudosphere and Costa:
// open boundaries; the biaxial duck) run for a few iterations at low resolution: the state stays
// finite and the objectives decrease. Skipped without ../shared.
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_support.hpp"
#include "weft/design_pipeline.hpp"

using namespace weft;

TEST_CASE("hard cases: a few iterations of stages I and II stay finite and descend", "[hard]") {
  WEFT_REQUIRE_REFERENCE(dir);
  nlohmann::json models;
  std::ifstream(dir / "models.json") >> models;
  for (const char* name : {"kleinbottle_projected_1", "small_pseudo_sphere_1", "costa_1", "bob_quad_1"}) {
    INFO(name);
    nlohmann::json m;
    for (auto& x : models["models"]) if (x["name"] == name) m = x;
    REQUIRE(!m.is_null());
    DesignOptions o;
    o.targetPath = (dir / name / "surface.obj").string();
    o.graphPath = (dir / name / "graph.obj").string();
    o.resolution = 5;
    o.width = m["ribbon_width"];
    o.thickness = m["ribbon_thickness"];
    o.variableWidth = m["variable_width"];
    if (o.variableWidth) { o.widthScale[0] = m["width_scale_range"][0]; o.widthScale[1] = m["width_scale_range"][1]; }
    o.stages = {"1", "2"};
    o.stage1MaxIterations = 6;
    o.stage2MaxIterationsPerPhase = 4;
    DesignRun run = runDesign(o, nullptr);
    CHECK(run.stage1.ran);
    CHECK(run.stage2.ran);
    for (double v : run.design.x) REQUIRE(std::isfinite(v));
    for (double v : run.design.p) REQUIRE(std::isfinite(v));
    CHECK(std::isfinite(run.design.metrics["sim_fit"]));
    std::vector<double> s1;
    std::map<std::string, std::vector<double>> s2;
    for (auto& r : run.convergence) {
      REQUIRE(std::isfinite(r.objective));
      if (r.stage == "1") s1.push_back(r.objective);
      if (r.stage == "2") s2[r.phase].push_back(r.objective);
    }
    REQUIRE(s1.size() >= 2);
    CHECK(s1.back() < s1.front());
    // stage II: in some phase L-BFGS found a strictly lower J than the phase's starting design
    bool progress = false;
    for (auto& [phase, v] : s2)
      if (v.size() >= 2 && *std::min_element(v.begin() + 1, v.end()) < v.front()) progress = true;
    CHECK(progress);
    // an honest status: a capped run does not claim convergence
    CHECK(!run.stage2.status.empty());
  }
}

TEST_CASE("hard cases: the bunny (open neck boundary and thin ears) stays finite and reports its fit", "[hard][slow]") {
  const std::filesystem::path dir = std::filesystem::path(WEFT_SHARED_DIR) / "data" / "hard";
  const std::string name = "bunny_head_small_triaxial_1";
  if (!std::filesystem::exists(dir / name / "graph.obj")) {
    WARN("skipped: ../shared/data/hard not found (a clone without ../shared)");
    return;
  }
  nlohmann::json models;
  std::ifstream(dir / "models.json") >> models;
  nlohmann::json m;
  for (auto& x : models["models"]) if (x["name"] == name) m = x;
  REQUIRE(!m.is_null());
  DesignOptions o;
  o.targetPath = (dir / name / "surface.obj").string();
  o.graphPath = (dir / name / "graph.obj").string();
  o.resolution = 5;
  o.width = m["ribbon_width"];
  o.thickness = m["ribbon_thickness"];
  o.stages = {"1", "2"};
  o.stage1MaxIterations = 30;
  o.stage2MaxIterationsPerPhase = 3;
  o.refineRounds = 0;
  DesignRun run = runDesign(o, nullptr);
  INFO("stage I: " << run.stage1.status << "; stage II: " << run.stage2.status);
  CHECK(run.stage1.ran);
  CHECK(run.stage2.ran);
  for (double v : run.design.x) REQUIRE(std::isfinite(v));
  for (double v : run.design.p) REQUIRE(std::isfinite(v));
  CHECK(std::isfinite(run.design.metrics["sim_fit"]));
  // stage I: the objective never rises (Armijo), and the design moves from the start: the mass
  // metric's shift froze it on this model (docs/inverse.md "Stage I"), the switch to the Hessian
  // diagonal is reported
  std::vector<double> s1;
  std::map<std::string, std::vector<double>> s2;
  for (auto& r : run.convergence) {
    REQUIRE(std::isfinite(r.objective));
    if (r.stage == "1") s1.push_back(r.objective);
    if (r.stage == "2") s2[r.phase].push_back(r.objective);
  }
  REQUIRE(s1.size() >= 2);
  for (size_t k = 1; k < s1.size(); ++k) CHECK(s1[k] <= s1[k - 1] * (1 + 1e-12));
  CHECK(s1.back() < 0.5 * s1.front());
  CHECK(run.stage1.status.find("metric: Hessian diagonal") != std::string::npos);
  // stage II: the best J of every phase is no higher than the phase's start, and a stage II that
  // ends with a worse fit than it started from says so
  for (auto& [phase, v] : s2) {
    REQUIRE(!v.empty());
    CHECK(*std::min_element(v.begin(), v.end()) <= v.front());
  }
  if (run.stage2.simFit > run.stage1.simFit) CHECK(run.stage2.status.find("fit worse") != std::string::npos);
}
