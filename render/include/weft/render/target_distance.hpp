// Unsigned distance from points to a triangle mesh (the design's target surface), for the
// distance colouring. A small bounding-volume hierarchy (median split, 4 triangles per leaf) with
// exact point-triangle distances (Ericson, Real-Time Collision Detection, 5.1.5) and
// branch-and-bound queries. Model units. Render-local until the core's surface query lands.
#pragma once
#include <Eigen/Core>
#include <array>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft::render {

class TargetDistance {
 public:
  explicit TargetDistance(const TriangleMesh& mesh);
  // Distance from p to the closest point of the mesh (0 for an empty mesh is never returned:
  // an empty mesh gives +infinity).
  double distance(const Eigen::Vector3d& p) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // triangle range in m_order for leaves
  };
  int build(int begin, int end);
  std::vector<std::array<Eigen::Vector3d, 3>> m_tris;
  std::vector<int> m_order;
  std::vector<Node> m_nodes;
};

// Squared distance from p to triangle (a, b, c).
double pointTriangleDistanceSquared(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace weft::render
