// Render module tests: headless GL determinism, geometry (over/under visible at crossings),
// camera fit, distance colouring and the BVH distance query. All run on the OSMesa backend.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <set>

#include "test_designs.hpp"
#include "weft/errors.hpp"
#include "weft/render/camera.hpp"
#include "weft/render/design_scene.hpp"
#include "weft/render/gl_backend.hpp"
#include "weft/render/render_design.hpp"
#include "weft/render/renderer.hpp"

namespace {

weft::render::Renderer& testRenderer() {
  static std::unique_ptr<weft::render::GlBackend> backend = weft::render::createHeadlessBackend();
  static weft::render::Renderer renderer(*backend);
  return renderer;
}

Eigen::Vector2d pixelOf(const weft::render::Camera& cam, const Eigen::Vector3d& p, int w, int h) {
  Eigen::Vector2d px;
  double depth;
  REQUIRE(cam.project(p, w, h, px, depth));
  return px;
}

}  // namespace

TEST_CASE("a tiny woven grid renders deterministically and is not empty", "[render]") {
  using namespace weft::render;
  weft::Design d = weft::test::wovenGrid(3);
  DesignRenderOptions opt;
  opt.width = 320;
  opt.height = 240;
  Image a = renderDesign(testRenderer(), d, opt);
  Image b = renderDesign(testRenderer(), d, opt);
  REQUIRE(a.width == 320);
  REQUIRE(a.pixels.size() == size_t(320 * 240));
  CHECK(a.pixels == b.pixels);
  // Not empty: many pixels differ from the background at the top-left corner, in several colours.
  uint32_t bg = a.at(0, 0);
  size_t differing = 0;
  std::set<uint32_t> colours;
  for (uint32_t p : a.pixels) {
    int dr = std::abs(Image::red(p) - Image::red(bg)), dg = std::abs(Image::green(p) - Image::green(bg)),
        db = std::abs(Image::blue(p) - Image::blue(bg));
    if (dr + dg + db > 60) ++differing;
    colours.insert(p & 0xf0f0f0u);
  }
  CHECK(differing > a.pixels.size() / 20);
  CHECK(colours.size() > 20);
}

TEST_CASE("the over ribbon is the one seen from above at every crossing", "[render]") {
  using namespace weft::render;
  weft::Design d = weft::test::wovenGrid(4);  // all centerlines in z = 0: the display bumps them
  DesignGeometry g = buildDesignGeometry(d);
  Scene scene;
  scene.ground = false;
  for (int r = 0; r < int(d.ribbons.size()); ++r)
    scene.meshes.push_back(ribbonMesh(g, r, [](int ribbon, int, const Eigen::Vector3d&) {
      return Eigen::Vector4f((ribbon + 1) / 255.0f, 0, 0, 1);  // ID colour
    }));
  RenderSettings s;
  s.width = 400;
  s.height = 400;
  s.flat = true;
  ViewDirection fromZ{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY()};
  Camera cam = fitCamera(g.allPoints(), fromZ, 1.0);
  Image img = testRenderer().render(scene, cam, s);
  int checked = 0;
  for (const auto& c : d.crossings) {
    Eigen::Vector2d px = pixelOf(cam, c.position, s.width, s.height);
    int id = Image::red(img.at(int(px.x()), int(px.y()))) - 1;
    int expectedOver = c.type == 1 ? c.ribbonA : c.ribbonB;
    CHECK(id == expectedOver);
    ++checked;
  }
  CHECK(checked == 16);
  // And from below the other ribbon shows.
  ViewDirection fromBelow{-Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY()};
  cam = fitCamera(g.allPoints(), fromBelow, 1.0);
  img = testRenderer().render(scene, cam, s);
  for (const auto& c : d.crossings) {
    Eigen::Vector2d px = pixelOf(cam, c.position, s.width, s.height);
    int id = Image::red(img.at(int(px.x()), int(px.y()))) - 1;
    CHECK(id == (c.type == 1 ? c.ribbonB : c.ribbonA));
  }
}

TEST_CASE("the camera fit keeps every point inside the image", "[render]") {
  using namespace weft::render;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3, 5);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 200; ++i) pts.emplace_back(u(rng), 0.3 * u(rng), u(rng));
  for (const std::string& v : viewNames()) {
    Camera cam = fitCamera(pts, namedView(v), 16.0 / 9.0);
    double minX = 1e9, maxX = -1e9, minY = 1e9, maxY = -1e9;
    for (const auto& p : pts) {
      Eigen::Vector2d px = pixelOf(cam, p, 1600, 900);
      minX = std::min(minX, px.x()), maxX = std::max(maxX, px.x());
      minY = std::min(minY, px.y()), maxY = std::max(maxY, px.y());
    }
    INFO("view " << v);
    CHECK(minX >= 0);
    CHECK(maxX <= 1600);
    CHECK(minY >= 0);
    CHECK(maxY <= 900);
    // Tight: some point comes within 10% of the frame's edge.
    double slack = std::min({minX / 1600, 1 - maxX / 1600, minY / 900, 1 - maxY / 900});
    CHECK(slack < 0.1);
  }
  CHECK_THROWS_AS(namedView("diagonal"), weft::InputError);
}

TEST_CASE("distance colouring follows the distance to the target", "[render]") {
  using namespace weft::render;
  // Three parallel ribbons at heights 0, 0.25, 0.5 above a flat target.
  weft::Design d = weft::test::wovenGrid(3);
  d.crossings.clear();
  d.ribbons.resize(3);
  for (int r = 0; r < 3; ++r) {
    d.ribbons[r].crossings.clear();
    for (auto& p : d.ribbons[r].points) p.z() = 0.25 * r;
  }
  weft::TriangleMesh target = weft::test::flatTarget(3);
  DesignRenderOptions opt;
  opt.width = 400;
  opt.height = 300;
  opt.color = ColorMode::Distance;
  opt.target = &target;
  opt.legend = false;
  opt.view = ViewDirection{Eigen::Vector3d(0, -0.3, 1).normalized(), Eigen::Vector3d::UnitY()};
  DesignRenderStats stats;
  Image img = renderDesign(testRenderer(), d, opt, &stats);
  CHECK(stats.maxDistanceMm == Approx((0.5 + 0.015) * 100).epsilon(1e-6));
  DesignGeometry g = buildDesignGeometry(d);
  Camera cam = designCamera(g, opt.view, 400.0 / 300.0);
  std::vector<uint32_t> samples;
  for (int r = 0; r < 3; ++r) {
    Eigen::Vector2d px = pixelOf(cam, Eigen::Vector3d(1, r, 0.25 * r + 0.015), 400, 300);
    samples.push_back(img.at(int(px.x()), int(px.y())));
  }
  // viridis: dark purple (low) -> teal -> yellow (high); the green channel rises with distance.
  CHECK(Image::green(samples[0]) + 30 < Image::green(samples[1]));
  CHECK(Image::green(samples[1]) + 30 < Image::green(samples[2]));
  // Moving the middle ribbon down to the target changes its colour to the low end.
  for (auto& p : d.ribbons[1].points) p.z() = 0;
  img = renderDesign(testRenderer(), d, opt, &stats);
  Eigen::Vector2d px = pixelOf(cam, Eigen::Vector3d(1, 1, 0.015), 400, 300);
  uint32_t moved = img.at(int(px.x()), int(px.y()));
  CHECK(Image::green(moved) + 30 < Image::green(samples[1]));
  CHECK_THROWS_AS(parseColorMode("rainbow"), weft::InputError);
}

