// CGAL AABB-tree implementation of weft::SurfaceQuery (see surface_query.hpp). The only file of
// the simulation that includes CGAL.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "weft/errors.hpp"
#include "weft/surface_query.hpp"

namespace weft {

namespace {
using K = CGAL::Simple_cartesian<double>;
using Point = K::Point_3;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Traits = CGAL::AABB_traits<K, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;

Eigen::Vector3d toEigen(const Point& p) { return {p.x(), p.y(), p.z()}; }
}  // namespace

struct SurfaceQuery::Impl {
  TriangleMesh mesh;
  std::vector<Triangle> triangles;
  Tree tree;
  double diagonal = 0;
};

SurfaceQuery::SurfaceQuery(const TriangleMesh& mesh) : m_impl(std::make_unique<Impl>()) {
  if (mesh.F.rows() == 0) throw InputError("surface: the target mesh has no faces");
  m_impl->mesh = mesh;
  auto& tris = m_impl->triangles;
  tris.reserve(mesh.F.rows());
  auto P = [&](int v) { return Point(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)); };
  for (int f = 0; f < mesh.F.rows(); ++f) tris.emplace_back(P(mesh.F(f, 0)), P(mesh.F(f, 1)), P(mesh.F(f, 2)));
  m_impl->tree.insert(tris.cbegin(), tris.cend());
  m_impl->tree.build();
  m_impl->tree.accelerate_distance_queries();
  m_impl->diagonal = weft::boundingBoxDiagonal(mesh.V);
}

SurfaceQuery::~SurfaceQuery() = default;

const TriangleMesh& SurfaceQuery::mesh() const { return m_impl->mesh; }
double SurfaceQuery::boundingBoxDiagonal() const { return m_impl->diagonal; }

ClosestPoint SurfaceQuery::closest(const Eigen::Vector3d& p) const {
  const auto res = m_impl->tree.closest_point_and_primitive(Point(p[0], p[1], p[2]));
  ClosestPoint cp;
  cp.point = toEigen(res.first);
  cp.face = int(res.second - m_impl->triangles.cbegin());
  cp.squaredDistance = (cp.point - p).squaredNorm();
  const auto& F = m_impl->mesh.F;
  const auto& V = m_impl->mesh.V;
  const Eigen::Vector3d a = V.row(F(cp.face, 0)), b = V.row(F(cp.face, 1)), c = V.row(F(cp.face, 2));
  // barycentric coordinates of the projection
  const Eigen::Vector3d v0 = b - a, v1 = c - a, v2 = cp.point - a;
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1), d20 = v2.dot(v0), d21 = v2.dot(v1);
  const double den = d00 * d11 - d01 * d01;
  double l1 = 0, l2 = 0;
  if (den > 0) {
    l1 = (d11 * d20 - d01 * d21) / den;
    l2 = (d00 * d21 - d01 * d20) / den;
  }
  cp.barycentric = Eigen::Vector3d(1 - l1 - l2, l1, l2);
  const double tol = 1e-12;
  int nz = 0;
  for (int i = 0; i < 3; ++i) nz += cp.barycentric[i] > tol ? 1 : 0;
  if (nz == 3 || den <= 0) {
    cp.featureDim = 2;
    cp.direction = v0.cross(v1).normalized();
  } else if (nz == 2) {
    cp.featureDim = 1;
    int zero = 0;
    for (int i = 0; i < 3; ++i)
      if (cp.barycentric[i] <= tol) zero = i;
    const Eigen::Vector3d q0 = V.row(F(cp.face, (zero + 1) % 3)), q1 = V.row(F(cp.face, (zero + 2) % 3));
    cp.direction = (q1 - q0).normalized();
  } else {
    cp.featureDim = 0;
    cp.direction.setZero();
  }
  return cp;
}

std::vector<ClosestPoint> SurfaceQuery::closest(const std::vector<Eigen::Vector3d>& points,
                                                int threads) const {
  std::vector<ClosestPoint> out(points.size());
  auto body = [&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, points.size(), 64), [&](const auto& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) out[i] = closest(points[i]);
    });
  };
  if (threads > 0) {
    tbb::task_arena arena(threads);
    arena.execute(body);
  } else {
    body();
  }
  return out;
}

double SurfaceQuery::squaredDistance(const Eigen::Vector3d& p) const {
  return m_impl->tree.squared_distance(Point(p[0], p[1], p[2]));
}

double SurfaceQuery::maxDistance(const std::vector<Eigen::Vector3d>& points, int threads) const {
  auto body = [&] {
    return tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, points.size(), 64), 0.0,
        [&](const auto& r, double m) {
          for (size_t i = r.begin(); i < r.end(); ++i) m = std::max(m, squaredDistance(points[i]));
          return m;
        },
        [](double a, double b) { return std::max(a, b); });
  };
  double m2 = 0;
  if (threads > 0) {
    tbb::task_arena arena(threads);
    m2 = arena.execute(body);
  } else {
    m2 = body();
  }
  return std::sqrt(m2);
}

}  // namespace weft
