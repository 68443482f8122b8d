// Edge-collapse decimation (see mesh_decimation.hpp).
#include "graph/mesh_decimation.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Edge_length_cost.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Midpoint_placement.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <vector>

namespace weft::detail {

TriangleMesh decimateMesh(const TriangleMesh& mesh, int targetVertices) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using SM = CGAL::Surface_mesh<K::Point_3>;
  namespace SMS = CGAL::Surface_mesh_simplification;
  if (mesh.V.rows() <= targetVertices) return mesh;
  SM sm;
  std::vector<SM::Vertex_index> vid(mesh.V.rows());
  for (int v = 0; v < mesh.V.rows(); ++v) vid[v] = sm.add_vertex(K::Point_3(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)));
  for (int f = 0; f < mesh.F.rows(); ++f)
    if (sm.add_face(vid[mesh.F(f, 0)], vid[mesh.F(f, 1)], vid[mesh.F(f, 2)]) == SM::null_face()) return mesh;
  // edges ~ 3 V on a closed mesh: stop at 3 x target edges
  SMS::Count_stop_predicate<SM> stop(size_t(3) * size_t(targetVertices));
  SMS::edge_collapse(sm, stop, CGAL::parameters::get_cost(SMS::Edge_length_cost<SM>())
                                   .get_placement(SMS::Midpoint_placement<SM>()));
  sm.collect_garbage();
  TriangleMesh out;
  out.V.resize(Eigen::Index(sm.number_of_vertices()), 3);
  std::vector<int> index(sm.num_vertices(), -1);
  int n = 0;
  for (SM::Vertex_index v : sm.vertices()) {
    const auto& p = sm.point(v);
    out.V.row(n) << p.x(), p.y(), p.z();
    index[v.idx()] = n++;
  }
  out.F.resize(Eigen::Index(sm.number_of_faces()), 3);
  int f = 0;
  for (SM::Face_index face : sm.faces()) {
    int c = 0;
    for (SM::Vertex_index v : CGAL::vertices_around_face(sm.halfedge(face), sm)) {
      if (c < 3) out.F(f, c) = index[v.idx()];
      ++c;
    }
    ++f;
  }
  return out;
}

}  // namespace weft::detail
