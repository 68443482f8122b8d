// CGAL part of the automatic weave graphs (see weft/auto_graph.hpp): isotropic remeshing of the
// target (CGAL Polygon_mesh_processing, Botsch & Kobbelt 2004 style split/collapse/flip/relax with
// projection onto the input) and closest-point projection onto the target (AABB tree).
// This is the only auto-graph translation unit that includes CGAL (slow to compile). Model units.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Surface_mesh.h>

#include <array>
#include <exception>
#include <limits>
#include <vector>

#include "auto_graph_detail.hpp"
#include "weft/errors.hpp"

namespace weft::auto_graph_detail {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

Mesh toSurfaceMesh(const TriangleMesh& target, const std::string& sourceName) {
  std::vector<Point> points;
  points.reserve(static_cast<size_t>(target.V.rows()));
  for (Eigen::Index i = 0; i < target.V.rows(); ++i)
    points.emplace_back(target.V(i, 0), target.V(i, 1), target.V(i, 2));
  std::vector<std::array<std::size_t, 3>> polygons;
  polygons.reserve(static_cast<size_t>(target.F.rows()));
  for (Eigen::Index f = 0; f < target.F.rows(); ++f) {
    std::array<std::size_t, 3> t;
    for (int k = 0; k < 3; ++k) {
      int v = target.F(f, k);
      if (v < 0 || v >= target.V.rows())
        throw InputError(sourceName, 0, "face " + std::to_string(f + 1) + " has a vertex index out of range");
      t[k] = static_cast<std::size_t>(v);
    }
    polygons.push_back(t);
  }
  PMP::repair_polygon_soup(points, polygons);
  if (polygons.empty()) throw InputError(sourceName, 0, "no non-degenerate faces to remesh");
  // Orienting duplicates vertices where the soup is not manifold, so the mesh below is valid.
  PMP::orient_polygon_soup(points, polygons);
  if (!PMP::is_polygon_soup_a_polygon_mesh(polygons))
    throw InputError(sourceName, 0, "the surface is not an orientable manifold; cannot remesh it");
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  if (!CGAL::is_valid_polygon_mesh(mesh) || mesh.number_of_faces() == 0)
    throw InputError(sourceName, 0, "the surface is not a valid manifold triangle mesh");
  return mesh;
}

TriangleMesh toTriangleMesh(const Mesh& mesh, const std::string& sourceName) {
  TriangleMesh out;
  out.V.resize(static_cast<Eigen::Index>(mesh.number_of_vertices()), 3);
  for (auto v : mesh.vertices()) {
    const Point& p = mesh.point(v);
    out.V.row(static_cast<Eigen::Index>(v.idx())) << p.x(), p.y(), p.z();
  }
  out.F.resize(static_cast<Eigen::Index>(mesh.number_of_faces()), 3);
  Eigen::Index row = 0;
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) out.F(row, k) = static_cast<int>(v.idx());
      ++k;
    }
    if (k != 3) throw InputError(sourceName, 0, "remeshing produced a non-triangular face");
    ++row;
  }
  return out;
}

}  // namespace

TriangleMesh remeshIsotropic(const TriangleMesh& target, double edgeLength, int iterations,
                             const std::string& sourceName, TriangleMesh* oriented) {
  Mesh mesh = toSurfaceMesh(target, sourceName);
  if (oriented) *oriented = toTriangleMesh(mesh, sourceName);
  try {
    // Long boundary edges first: the remesher only splits constrained (border) edges gradually.
    std::vector<Mesh::Edge_index> border;
    std::vector<Mesh::Halfedge_index> borderHalfedges;
    PMP::border_halfedges(faces(mesh), mesh, std::back_inserter(borderHalfedges));
    for (auto h : borderHalfedges) border.push_back(mesh.edge(h));
    if (!border.empty()) PMP::split_long_edges(border, edgeLength, mesh);
    PMP::isotropic_remeshing(faces(mesh), edgeLength, mesh,
                             CGAL::parameters::number_of_iterations(static_cast<unsigned>(iterations))
                                 .protect_constraints(false)
                                 .collapse_constraints(true)
                                 .relax_constraints(true)
                                 .number_of_relaxation_steps(2));
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(sourceName, 0, std::string("isotropic remeshing failed: ") + e.what());
  }
  mesh.collect_garbage();
  return toTriangleMesh(mesh, sourceName);
}

TriangleMesh refineLongEdges(const TriangleMesh& target, double maxEdge, const std::string& sourceName,
                             TriangleMesh* oriented) {
  Mesh mesh = toSurfaceMesh(target, sourceName);
  if (oriented) *oriented = toTriangleMesh(mesh, sourceName);
  try {
    std::vector<Mesh::Edge_index> all(mesh.edges().begin(), mesh.edges().end());
    PMP::split_long_edges(all, maxEdge, mesh);
  } catch (const std::exception& e) {
    throw InputError(sourceName, 0, std::string("refining the surface failed: ") + e.what());
  }
  mesh.collect_garbage();
  return toTriangleMesh(mesh, sourceName);
}

struct SurfaceProjector::Impl {
  using Primitive = CGAL::AABB_triangle_primitive<Kernel, std::vector<Triangle>::const_iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
  std::vector<Triangle> triangles;
  std::vector<Eigen::Vector3d> normals;  // unit, per triangle
  Tree tree;
};

SurfaceProjector::SurfaceProjector(const TriangleMesh& target) : m_impl(std::make_unique<Impl>()) {
  auto point = [&](int v) { return Point(target.V(v, 0), target.V(v, 1), target.V(v, 2)); };
  for (Eigen::Index f = 0; f < target.F.rows(); ++f) {
    Triangle t(point(target.F(f, 0)), point(target.F(f, 1)), point(target.F(f, 2)));
    if (t.is_degenerate()) continue;
    m_impl->triangles.push_back(t);
    Eigen::Vector3d a = target.V.row(target.F(f, 0)), b = target.V.row(target.F(f, 1)),
                    c = target.V.row(target.F(f, 2));
    m_impl->normals.push_back((b - a).cross(c - a).normalized());
  }
  if (m_impl->triangles.empty()) throw InputError("target", 0, "no non-degenerate triangles");
  m_impl->tree.insert(m_impl->triangles.cbegin(), m_impl->triangles.cend());
  m_impl->tree.build();
  m_impl->tree.accelerate_distance_queries();
}

SurfaceProjector::~SurfaceProjector() = default;

Eigen::Vector3d SurfaceProjector::closestPoint(const Eigen::Vector3d& p) const {
  Point q = m_impl->tree.closest_point(Point(p.x(), p.y(), p.z()));
  return {q.x(), q.y(), q.z()};
}

Eigen::Vector3d SurfaceProjector::closestPointFacing(const Eigen::Vector3d& p, const Eigen::Vector3d& normal,
                                                    double radius) const {
  if (!(normal.norm() > 0) || !(radius > 0)) return closestPoint(p);
  const Point query(p.x(), p.y(), p.z());
  // Fast path: the global closest point already lies on a same-facing triangle.
  auto closest = m_impl->tree.closest_point_and_primitive(query);
  size_t ci = static_cast<size_t>(closest.second - m_impl->triangles.cbegin());
  if (m_impl->normals[ci].dot(normal) > 0) return {closest.first.x(), closest.first.y(), closest.first.z()};
  CGAL::Bbox_3 box(p.x() - radius, p.y() - radius, p.z() - radius, p.x() + radius, p.y() + radius,
                   p.z() + radius);
  std::vector<Impl::Primitive::Id> hits;
  m_impl->tree.all_intersected_primitives(box, std::back_inserter(hits));
  auto project = Kernel().construct_projected_point_3_object();
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d result = p;
  bool found = false;
  for (auto it : hits) {
    size_t i = static_cast<size_t>(it - m_impl->triangles.cbegin());
    if (m_impl->normals[i].dot(normal) <= 0) continue;
    Point q = project(*it, query);
    double d = CGAL::to_double(CGAL::squared_distance(q, query));
    if (d < best) best = d, result = {q.x(), q.y(), q.z()}, found = true;
  }
  return found ? result : Eigen::Vector3d(closest.first.x(), closest.first.y(), closest.first.z());
}

}  // namespace weft::auto_graph_detail
