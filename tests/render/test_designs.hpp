// Small designs built in code for the render tests: a woven grid of straight ribbons and
// a ribbon lifted off a flat target. Model units; crossings sit at edge midpoints as in design.json.
#pragma once
#include <Eigen/Core>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"

namespace weft::test {

// n ribbons along x (ids 0..n-1) and n along y (ids n..2n-1), spacing 1, in the plane z = 0,
// `res` edges per segment (even), alternating over/under (crossing (i, j): the x ribbon is over
// when i + j is even). Crossing id = i * n + j.
inline Design wovenGrid(int n, int res = 8, double width = 0.3) {
  Design d;
  d.resolution = res;
  d.thickness = 0.03;
  d.mmPerUnit = 100;
  const double dx = 1.0 / res;
  const int edges = (n + 1) * res - 1;  // from -1 to n, crossings at edge midpoints
  for (int family = 0; family < 2; ++family)
    for (int i = 0; i < n; ++i) {
      DesignRibbon r;
      r.id = family * n + i;
      r.label = "R" + std::to_string(r.id + 1);
      for (int k = 0; k <= edges; ++k) {
        double s = -1 + (k + 0.5) * dx;
        r.points.push_back(family == 0 ? Eigen::Vector3d(s, i, 0) : Eigen::Vector3d(i, s, 0));
      }
      r.normals.assign(edges, Eigen::Vector3d::UnitZ());
      r.widths.assign(edges, width);
      r.restLengths.assign(edges, dx);
      r.turningAngles.assign(edges, 0.0);
      d.ribbons.push_back(r);
    }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      DesignCrossing c;
      c.id = i * n + j;
      c.position = Eigen::Vector3d(j, i, 0);
      c.normal = Eigen::Vector3d::UnitZ();
      c.ribbonA = i;      // x ribbon
      c.ribbonB = n + j;  // y ribbon
      bool xOver = (i + j) % 2 == 0;
      c.type = xOver ? 1 : -1;
      d.crossings.push_back(c);
    }
  // Crossing refs in order along each ribbon.
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      bool xOver = (i + j) % 2 == 0;
      int edge = (j + 1) * res - 1;
      d.ribbons[i].crossings.push_back({i * n + j, (edge + 0.5) * dx, edge, xOver});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      bool xOver = (i + j) % 2 == 0;
      int edge = (i + 1) * res - 1;
      d.ribbons[n + j].crossings.push_back({i * n + j, (edge + 0.5) * dx, edge, !xOver});
    }
  return d;
}

// A square target in the plane z = 0 covering [-2, 2 + size]^2.
inline TriangleMesh flatTarget(double size) {
  TriangleMesh m;
  m.V.resize(4, 3);
  m.V << -2, -2, 0, 2 + size, -2, 0, 2 + size, 2 + size, 0, -2, 2 + size, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  return m;
}

}  // namespace weft::test
