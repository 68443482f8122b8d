// Tests of the scan comparison (weft/analysis/scan_compare.hpp): the predicted weave sampled as a
// scan, moved by a known rigid motion, noised along the normals and given a known bump, is
// registered back within the noise and the bump's height is measured to 5 %; PLY/OBJ reading.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <fstream>
#include <random>

#include "test_support.hpp"
#include "weft/analysis/design_model.hpp"
#include "weft/analysis/scan_compare.hpp"
#include "weft/errors.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/weave_model.hpp"

namespace {

// A 5 x 5 biaxial grid lifted onto a saddle (no continuous symmetry to slide along).
weft::Design saddleDesign() {
  weft::WeaveGraph g;
  const int n = 5;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double u = 0.3 * (i - 2), v = 0.3 * (j - 2);
      g.nodes.emplace_back(u, v, 0.8 * (u * u - 0.6 * v * v) + 0.1 * u);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if (i + 1 < n) g.edges.push_back({{j * n + i, j * n + i + 1}});
      if (j + 1 < n) g.edges.push_back({{j * n + i, (j + 1) * n + i}});
    }
  weft::validateAndMergeGraph(g, "saddle");
  weft::RibbonNetwork net = weft::RibbonNetwork::build(g, "saddle");
  weft::sim::WeaveMaterial mat;
  mat.width = 0.1;
  mat.thickness = 0.007;
  weft::sim::WeaveModel model(net, 8, mat);
  weft::Design d;
  d.ribbons = model.extractRibbons();
  Eigen::AlignedBox3d box;
  for (const auto& r : d.ribbons)
    for (const auto& p : r.points) box.extend(p);
  d.bboxDiagonal = box.diagonal().norm();
  return d;
}

}  // namespace

TEST_CASE("scan comparison: a moved, noised, bumped copy of the weave is registered back", "[analysis][scan]") {
  const weft::Design d = saddleDesign();
  const double diag = d.bboxDiagonal;
  const weft::TriangleMesh mesh = weft::analysis::ribbonSurfaceMesh(d);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0, 1);
  std::normal_distribution<double> N(0, 1);
  // area-weighted samples of the ribbon mid-surfaces
  std::vector<double> cum;
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cum.push_back(total);
  }
  const double sigma = 2e-4 * diag, bumpHeight = 0.03 * diag, bumpRadius = 0.08 * diag;
  const Eigen::Vector3d bumpCentre = d.ribbons[2].points[d.ribbons[2].points.size() / 2 + 4];
  std::vector<Eigen::Vector3d> clean, scan;
  for (int k = 0; k < 30000; ++k) {
    const size_t f = std::lower_bound(cum.begin(), cum.end(), U(rng) * total) - cum.begin();
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    double s = U(rng), t = U(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    const Eigen::Vector3d p = a + s * (b - a) + t * (c - a);
    const Eigen::Vector3d nrm = (b - a).cross(c - a).normalized();
    const double r = (p - bumpCentre).norm();
    const double bump = r < bumpRadius ? bumpHeight * std::pow(1 - (r / bumpRadius) * (r / bumpRadius), 2) : 0;
    clean.push_back(p);
    scan.push_back(p + (sigma * N(rng) + bump) * nrm);
  }
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.3, -0.2, 0.5);
  for (auto& p : scan) p = R * p + t;
  const auto res = weft::analysis::compareScan(d, scan);
  // registration error on the noise-free points
  double err2 = 0, errMax = 0;
  for (const auto& p : clean) {
    const double e = (res.rotation * (R * p + t) + res.translation - p).norm();
    err2 += e * e;
    errMax = std::max(errMax, e);
  }
  const double rmsErr = std::sqrt(err2 / clean.size());
  const double angle = Eigen::AngleAxisd(res.rotation * R).angle();
  INFO("start " << res.bestStart << ", " << res.iterations << " ICP iterations, rms " << res.rms / diag
                << " diag; registration error rms " << rmsErr / diag << ", max " << errMax / diag << " diag, angle "
                << angle << " rad; max distance " << res.max / diag << " vs bump " << bumpHeight / diag << ", p95 "
                << res.p95 / diag << ", mean " << res.mean / diag);
  CHECK(rmsErr < sigma);
  CHECK(errMax < 3 * sigma);
  CHECK(std::abs(res.max / bumpHeight - 1) < 0.05);
  CHECK(res.p95 < 4 * sigma);
  // per ribbon: the bumped ribbon holds the maximum
  int worst = 0;
  for (size_t k = 0; k < res.ribbons.size(); ++k)
    if (res.ribbons[k].max > res.ribbons[worst].max) worst = (int)k;
  CHECK(res.ribbons[worst].max == Approx(res.max));
  int points = 0;
  for (const auto& rd : res.ribbons) points += rd.points;
  CHECK(points == (int)scan.size());
}

TEST_CASE("scan points from PLY (ascii, binary) and OBJ; malformed files are input errors", "[analysis][scan]") {
  const auto dir = weft::test::tempDir("scan");
  const std::vector<Eigen::Vector3d> pts = [] {
    std::vector<Eigen::Vector3d> v;
    for (int i = 0; i < 12; ++i) v.emplace_back(i, 0.5 * i, -0.25 * i);
    return v;
  }();
  {
    std::ofstream os(dir / "a.ply");
    os << "ply\nformat ascii 1.0\nelement vertex 12\nproperty float x\nproperty float y\nproperty float z\n"
          "property uchar red\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
    for (const auto& p : pts) os << p.x() << ' ' << p.y() << ' ' << p.z() << " 7\n";
  }
  {
    std::ofstream os(dir / "b.ply", std::ios::binary);
    os << "ply\nformat binary_little_endian 1.0\ncomment x\nelement vertex 12\nproperty double x\nproperty double y\n"
          "property double z\nproperty float nx\nend_header\n";
    for (const auto& p : pts) {
      double xyz[3] = {p.x(), p.y(), p.z()};
      float nx = 1;
      os.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
      os.write(reinterpret_cast<const char*>(&nx), sizeof nx);
    }
  }
  {
    std::ofstream os(dir / "c.obj");
    os << "# scan\n";
    for (const auto& p : pts) os << "v " << p.x() << ' ' << p.y() << ' ' << p.z() << "\n";
    os << "f 1 2 3\n";
  }
  for (const char* f : {"a.ply", "b.ply", "c.obj"}) {
    INFO(f);
    const auto got = weft::analysis::readScanPoints((dir / f).string());
    REQUIRE(got.size() == pts.size());
    for (size_t i = 0; i < pts.size(); ++i) CHECK((got[i] - pts[i]).norm() < 1e-6);
  }
  {
    std::ofstream os(dir / "short.ply", std::ios::binary);
    os << "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    float v[3] = {1, 2, 3};
    os.write(reinterpret_cast<const char*>(v), sizeof v);
  }
  CHECK_THROWS_AS(weft::analysis::readScanPoints((dir / "short.ply").string()), weft::InputError);
  CHECK_THROWS_AS(weft::analysis::readScanPoints((dir / "missing.ply").string()), weft::InputError);
}
