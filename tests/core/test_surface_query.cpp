// SurfaceQuery (CGAL AABB tree): closest points and distances equal the brute-force minimum over
// all triangles, and the reported feature (face interior, edge, vertex) is where the point lands.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "fixtures.hpp"
#include "weft/surface_query.hpp"

TEST_CASE("surface query: distances equal the brute-force minimum on a bumpy grid") {
  const int n = 12;
  weft::TriangleMesh m;
  m.V.resize(n * n, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m.V.row(i * n + j) << i * 0.1, j * 0.1, 0.05 * std::sin(i + 2.0 * j);
  m.F.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j;
      m.F.row(f++) << a, a + n, a + n + 1;
      m.F.row(f++) << a, a + n + 1, a + 1;
    }
  weft::SurfaceQuery q(m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 1.4);
  std::vector<Eigen::Vector3d> pts;
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    Eigen::Vector3d p(u(rng), u(rng), 0.5 * u(rng));
    const double brute = weft::test::bruteForceDistance(p, m);
    worst = std::max(worst, brute);
    pts.push_back(p);
    CHECK(std::sqrt(q.squaredDistance(p)) == Approx(brute).margin(1e-12));
    const weft::ClosestPoint c = q.closest(p);
    CHECK((c.point - p).norm() == Approx(brute).margin(1e-12));
    // the closest point lies on its face: barycentric coordinates reproduce it
    const Eigen::Vector3d onFace = c.barycentric[0] * m.V.row(m.F(c.face, 0)).transpose() +
                                   c.barycentric[1] * m.V.row(m.F(c.face, 1)).transpose() +
                                   c.barycentric[2] * m.V.row(m.F(c.face, 2)).transpose();
    CHECK((onFace - c.point).norm() < 1e-12);
  }
  CHECK(q.maxDistance(pts, 2) == Approx(worst).margin(1e-12));
}

TEST_CASE("surface query: the reference point-triangle distance in its three regions") {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  CHECK(weft::test::pointTriangleDistance({0.2, 0.2, 0.7}, a, b, c) == Approx(0.7));  // face
  CHECK(weft::test::pointTriangleDistance({0.5, -2, 0}, a, b, c) == Approx(2));       // edge
  CHECK(weft::test::pointTriangleDistance({-3, -4, 0}, a, b, c) == Approx(5));        // vertex
  weft::TriangleMesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  weft::SurfaceQuery q(m);
  CHECK(q.closest({0.2, 0.2, 0.7}).featureDim == 2);
  CHECK(q.closest({0.5, -2, 0}).featureDim == 1);
  CHECK(q.closest({-3, -4, 0}).featureDim == 0);
}
