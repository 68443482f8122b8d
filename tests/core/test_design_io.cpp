// Topology design and design.json: round trip, and every malformed file is one clear error.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "fixtures.hpp"
#include "test_support.hpp"
#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/topology_design.hpp"

using namespace weft;

namespace {
Design gridDesign(int m, int resolution) {
  WeaveGraph g = weft::test::planarGridGraph(m);
  validateAndMergeGraph(g, "grid");
  RibbonNetwork net = RibbonNetwork::build(g);
  TopologyDesignOptions o;
  o.resolution = resolution;
  o.extent = Eigen::Vector3d(m, m, 0.1);
  o.bboxDiagonal = o.extent.norm();
  return makeTopologyDesign(net, o);
}
}  // namespace

TEST_CASE("topology design: edge counts, lengths and crossing positions follow the graph") {
  const int m = 3, n = 8;
  Design d = gridDesign(m, n);
  REQUIRE(d.ribbons.size() == 2 * (m + 1));
  CHECK(d.thickness == Approx(0.07 / 3.0).epsilon(0.02));
  CHECK(d.mmPerUnit == Approx(250.0 / m));
  for (auto& r : d.ribbons) {
    INFO(r.label);
    const size_t ne = r.restLengths.size();
    CHECK(ne == (size_t)(m * (n - 1) + 1));  // open ribbon: m segments of n-1 edges + the last joint edge
    CHECK(r.points.size() == ne + 1);
    CHECK(r.normals.size() == ne);
    CHECK(r.turningAngles.size() == ne);
    CHECK(r.turningAngles[0] == 0.0);
    // A grid line: m graph edges + one joint edge (half an edge beyond each end).
    CHECK(r.totalRestLength() == Approx(m + 1.0 / (n - 1)).epsilon(0.01));
    REQUIRE(r.crossings.size() == (size_t)(m + 1));
    for (size_t k = 1; k < r.crossings.size(); ++k) {
      CHECK(r.crossings[k].arclength > r.crossings[k - 1].arclength);
      CHECK(r.crossings[k].arclength - r.crossings[k - 1].arclength == Approx(1.0).epsilon(0.05));
    }
    // Crossing marks lie at the graph nodes (up to the thickness offset).
    for (auto& c : r.crossings) {
      Eigen::Vector3d mid = 0.5 * (r.points[c.edge] + r.points[c.edge + 1]);
      CHECK((mid - d.crossings[c.crossing].position).norm() <= 0.5 * d.thickness + 1e-12);
    }
  }
  // Over/under: at every crossing exactly one of the two ribbons is over.
  std::vector<int> overCount(d.crossings.size(), 0), refCount(d.crossings.size(), 0);
  for (auto& r : d.ribbons)
    for (auto& c : r.crossings) { overCount[c.crossing] += c.over; ++refCount[c.crossing]; }
  for (size_t c = 0; c < d.crossings.size(); ++c) {
    CHECK(refCount[c] == 2);
    CHECK(overCount[c] == 1);
  }
}

TEST_CASE("topology design of a closed ring integrates back to a closed planar curve") {
  WeaveGraph g = weft::test::webGraph(3, 8);
  validateAndMergeGraph(g, "web");
  RibbonNetwork net = RibbonNetwork::build(g);
  REQUIRE(net.ribbons().size() == 3 + 8);
  TopologyDesignOptions o;
  o.resolution = 10;
  Design d = makeTopologyDesign(net, o);
  int rings = 0;
  for (auto& r : d.ribbons) {
    if (!r.closed) {
      // spokes are straight
      for (double a : r.turningAngles) CHECK(std::abs(a) < 1e-9);
      continue;
    }
    ++rings;
    double total = 0;
    for (double a : r.turningAngles) total += a;
    // a simple closed planar curve turns by +-2 pi in total
    CHECK(std::abs(std::abs(total) - 2 * M_PI) < 1e-6);
  }
  CHECK(rings == 3);
}

TEST_CASE("design.json round trip is exact") {
  Design d = gridDesign(2, 6);
  size_t segments = 0;
  for (const auto& r : d.ribbons) segments += r.segments.size();
  d.p.assign(segments * 6, 0.5);  // p has resolution entries per segment (the reader checks)
  d.p[0] = 1.0, d.p[1] = 2.5, d.p[2] = -3.25;
  d.x = {0.125};
  d.metrics["sim_fit"] = 0.0123;
  d.crossings[1].separationForce = 0.5;
  auto dir = weft::test::tempDir("design");
  std::string path = (dir / "design.json").string();
  saveDesign(d, path);
  Design e = loadDesign(path);
  REQUIRE(e.ribbons.size() == d.ribbons.size());
  CHECK(e.p == d.p);
  CHECK(e.x == d.x);
  CHECK(e.metrics["sim_fit"] == 0.0123);
  CHECK(e.crossings[1].separationForce == 0.5);
  for (size_t r = 0; r < d.ribbons.size(); ++r) {
    CHECK(e.ribbons[r].restLengths == d.ribbons[r].restLengths);
    CHECK(e.ribbons[r].turningAngles == d.ribbons[r].turningAngles);
    CHECK(e.ribbons[r].label == d.ribbons[r].label);
    REQUIRE(e.ribbons[r].points.size() == d.ribbons[r].points.size());
    for (size_t k = 0; k < d.ribbons[r].points.size(); ++k)
      CHECK((e.ribbons[r].points[k] - d.ribbons[r].points[k]).norm() == 0.0);
  }
}

TEST_CASE("design.json: malformed files give one clear error naming the file") {
  Design d = gridDesign(2, 6);
  auto dir = weft::test::tempDir("baddesign");
  std::string good = (dir / "good.json").string();
  saveDesign(d, good);
  std::string text;
  {
    std::ifstream in(good);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto errorOf = [&](const std::string& name, const std::string& content) {
    std::string p = weft::test::writeText((dir / name).string(), content);
    try {
      loadDesign(p);
    } catch (const InputError& e) {
      std::string msg = e.what();
      CHECK(msg.find(p) == 0);
      return msg;
    }
    return std::string();
  };
  CHECK(errorOf("trunc.json", text.substr(0, text.size() / 2)).find("not valid JSON") != std::string::npos);
  CHECK(errorOf("empty.json", "").find("empty file") != std::string::npos);
  CHECK(errorOf("array.json", "[1,2]").find("expected a JSON object") != std::string::npos);
  std::string wrongSchema = text;
  wrongSchema.replace(wrongSchema.find("weft.design/1"), 13, "weft.design/9");
  CHECK(errorOf("schema.json", wrongSchema).find("unsupported") != std::string::npos);
  nlohmann::json j = nlohmann::json::parse(text);
  j["ribbons"][0]["rest_lengths"][0] = -1.0;
  CHECK(errorOf("neg.json", j.dump()).find("ribbons[0].rest_lengths") != std::string::npos);
  j = nlohmann::json::parse(text);
  j["ribbons"][1]["widths"].erase(0);
  CHECK(errorOf("widths.json", j.dump()).find("ribbons[1].widths") != std::string::npos);
  j = nlohmann::json::parse(text);
  j["ribbons"][0]["crossings"][0]["crossing"] = 9999;
  CHECK(errorOf("ref.json", j.dump()).find("out of range") != std::string::npos);
  j = nlohmann::json::parse(text);
  j.erase("thickness");
  CHECK(errorOf("missing.json", j.dump()).find("'thickness': missing") != std::string::npos);
}

TEST_CASE("design.json: no writer emits a non-finite number, the reader checks physical ranges", "[design_io][issue23]") {
  Design d = gridDesign(2, 5);
  d.metrics["sim_fit"] = std::numeric_limits<double>::infinity();
  try {
    designJsonText(d);
    FAIL("a design with sim_fit inf was serialised");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("'metrics.sim_fit' is not a finite number") != std::string::npos);
  }
  d.metrics["sim_fit"] = 0.01;
  d.ribbons[1].points[2].y() = std::nan("");
  CHECK_THROWS_AS(designJsonText(d), InputError);
  d = gridDesign(2, 5);
  const std::string good = designJsonText(d);
  CHECK_NOTHROW(parseDesign(good, "d.json"));
  auto mutated = [&](const std::function<void(nlohmann::json&)>& f) {
    nlohmann::json j = nlohmann::json::parse(good);
    f(j);
    try {
      parseDesign(j.dump(), "d.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(mutated([](nlohmann::json& j) { j["young_modulus"] = 0; }).find("young_modulus") != std::string::npos);
  CHECK(mutated([](nlohmann::json& j) { j["young_modulus"] = -5; }).find("young_modulus") != std::string::npos);
  CHECK(mutated([](nlohmann::json& j) { j["poisson"] = -1; }).find("poisson") != std::string::npos);
  CHECK(mutated([](nlohmann::json& j) { j["poisson"] = 0.5; }).find("poisson") != std::string::npos);
  CHECK(mutated([](nlohmann::json& j) { j["poisson"] = 5; }).find("poisson") != std::string::npos);
  CHECK(mutated([](nlohmann::json& j) { j["poisson"] = 0.49; }).empty());
  CHECK(mutated([](nlohmann::json& j) { j["metrics"]["sim_fit"] = nullptr; }).find("metrics.sim_fit") != std::string::npos);
  size_t segments = 0;
  for (auto& r : d.ribbons) segments += r.segments.size();
  const size_t np = segments * 5;
  CHECK(mutated([&](nlohmann::json& j) { j["p"] = std::vector<double>(np, 0.1); j["x"] = {1.0}; }).empty());
  CHECK(mutated([&](nlohmann::json& j) { j["p"] = std::vector<double>(np * 6000, 0.1); j["x"] = {1.0}; })
            .find("field 'p': expected " + std::to_string(np)) != std::string::npos);
  CHECK(mutated([&](nlohmann::json& j) { j["p"] = std::vector<double>(np + 1, 0.1); j["x"] = {1.0}; }).find("'p'") !=
        std::string::npos);
}

TEST_CASE("design.json: run timings and the thread count are stripped for the deterministic design.json", "[design_io][issue23]") {
  Design d = gridDesign(2, 5);
  d.parameters = {{"width", 0.1}, {"threads", 2}, {"stage_reports", {{"stage1", {{"seconds", 1.5}, {"cpu_seconds", 2.5}, {"iterations", 7}}}}}};
  stripRunTimings(d);
  CHECK(d.parameters == nlohmann::json({{"width", 0.1}, {"stage_reports", {{"stage1", {{"iterations", 7}}}}}}));
  const std::string text = designJsonText(d);
  CHECK(designContentHash(parseDesign(text, "x")) == designContentHash(parseDesign(text, "y")));
  Design other = parseDesign(text, "x");
  other.ribbons[0].widths[0] *= 1.5;
  CHECK(designContentHash(other) != designContentHash(parseDesign(text, "x")));
}
