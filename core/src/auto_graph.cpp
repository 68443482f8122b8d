// Automatic weaving graphs (weft/auto_graph.hpp): medial graphs of remeshed targets.
//
// Triaxial: isotropic triangle remesh (auto_graph_cgal.cpp) -> medial graph (kagome weave).
// Biaxial: isotropic triangle remesh at sqrt(2) L -> pairing of adjacent triangles into rhombi
// (greedy breadth-first growth: each new pair removes the edge most parallel to its neighbour's
// removed diagonal, so regular lattice regions become strips of parallel rhombi) -> one
// Catmull-Clark-style split (n-gon -> n quads through face point and edge points) -> relaxation
// towards squares (per-quad best-fit square, Procrustes with scale; vertices move to the average
// of their targets and are projected back onto the target; boundary vertices slide along the
// boundary, corners stay) -> medial graph (ribbons along the quads' diagonals, crossing at ~90 deg).
// All geometry in model units; every output node is a closest point on the target.
#include "weft/auto_graph.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <memory>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

#include "auto_graph_detail.hpp"
#include "graph/lattice_extraction.hpp"
#include "graph/lattice_scale.hpp"
#include "graph/position_field.hpp"
#include "weft/errors.hpp"
#include "weft/graph/direction_field.hpp"
#include "weft/ribbon_network.hpp"

namespace weft {
namespace {

using Vec3 = Eigen::Vector3d;

std::uint64_t edgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

// Undirected edges of a polygon mesh and their incident faces.
struct EdgeTopology {
  std::vector<std::array<int, 2>> edges;      // vertex pairs (a < b)
  std::vector<std::vector<int>> edgeFaces;    // faces incident to each edge (1 = boundary)
  std::vector<std::vector<int>> faceEdges;    // face f: edge of (v_i, v_{i+1}) at index i
};

EdgeTopology buildEdgeTopology(const PolygonMesh& mesh) {
  EdgeTopology topo;
  std::unordered_map<std::uint64_t, int> index;
  index.reserve(mesh.faces.size() * 3);
  topo.faceEdges.resize(mesh.faces.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& face = mesh.faces[f];
    const size_t n = face.size();
    for (size_t i = 0; i < n; ++i) {
      int a = face[i], b = face[(i + 1) % n];
      auto [it, inserted] = index.emplace(edgeKey(a, b), static_cast<int>(topo.edges.size()));
      if (inserted) {
        topo.edges.push_back({std::min(a, b), std::max(a, b)});
        topo.edgeFaces.emplace_back();
      }
      topo.edgeFaces[it->second].push_back(static_cast<int>(f));
      topo.faceEdges[f].push_back(it->second);
    }
  }
  return topo;
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) { parent[find(a)] = find(b); }
};

double triangleArea(const TriangleMesh& m) {
  double area = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    Vec3 a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

// Area-weighted normal of a polygon (Newell), not normalised.
Vec3 newellNormal(const PolygonMesh& mesh, const std::vector<int>& face) {
  Vec3 n = Vec3::Zero();
  for (size_t i = 0; i < face.size(); ++i) {
    Vec3 a = mesh.V.row(face[i]), b = mesh.V.row(face[(i + 1) % face.size()]);
    n += a.cross(b);
  }
  return 0.5 * n;
}

PolygonMesh toPolygonMesh(const TriangleMesh& m) {
  PolygonMesh p;
  p.V = m.V;
  p.faces.reserve(static_cast<size_t>(m.F.rows()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) p.faces.push_back({m.F(f, 0), m.F(f, 1), m.F(f, 2)});
  return p;
}

// Checks the remeshed surface: edge-manifold and one connected component.
void requireSingleManifoldComponent(const PolygonMesh& mesh, const EdgeTopology& topo,
                                    const std::string& source) {
  UnionFind uf(mesh.faces.size());
  for (const auto& ef : topo.edgeFaces) {
    if (ef.size() > 2) throw InputError(source, 0, "the surface has a non-manifold edge");
    if (ef.size() == 2) uf.unite(ef[0], ef[1]);
  }
  std::unordered_set<int> roots;
  for (size_t f = 0; f < mesh.faces.size(); ++f) roots.insert(uf.find(static_cast<int>(f)));
  if (roots.size() > 1)
    throw InputError(source, 0,
                     "the surface has " + std::to_string(roots.size()) +
                         " connected components; weft graph needs one connected surface");
}

// ---------------------------------------------------------------------------------------------
// Biaxial: rhombus pairing, quad split, square relaxation.

// Pairing limits (degrees), chosen on the reference surfaces: stricter dihedral limits leave
// many more unpaired triangles (singularities) without fewer distorted crossings.
constexpr double kMaxPairDihedral = 60.0;
constexpr double kMaxPairAngle = 170.0;
// Returns, for each triangle, its partner across a shared edge or -1 (left over).
std::vector<int> pairTriangles(const PolygonMesh& mesh, const EdgeTopology& topo) {
  const int nf = static_cast<int>(mesh.faces.size());
  std::vector<int> partner(nf, -1);
  std::vector<Vec3> normal(nf);
  for (int f = 0; f < nf; ++f) {
    const auto& t = mesh.faces[f];
    Vec3 a = mesh.V.row(t[0]), b = mesh.V.row(t[1]), c = mesh.V.row(t[2]);
    Vec3 n = (b - a).cross(c - a);
    normal[f] = n.norm() > 0 ? Vec3(n.normalized()) : Vec3::UnitZ();
  }
  auto edgeDir = [&](int e) {
    Vec3 d = mesh.V.row(topo.edges[e][1]) - mesh.V.row(topo.edges[e][0]);
    return d.norm() > 0 ? Vec3(d.normalized()) : Vec3::UnitX();
  };
  auto other = [&](int e, int f) {
    const auto& ef = topo.edgeFaces[e];
    if (ef.size() != 2) return -1;
    return ef[0] == f ? ef[1] : ef[0];
  };
  struct Pair {
    int f0, f1;
    Vec3 dir;  // the removed diagonal
  };
  std::deque<Pair> queue;
  // Removing an edge lowers its endpoints' valence; keep every vertex at valence >= 3 so that no
  // two quads share two consecutive edges (their medial edges would coincide).
  std::vector<int> valence(static_cast<size_t>(mesh.V.rows()), 0);
  for (const auto& e : topo.edges) ++valence[e[0]], ++valence[e[1]];
  // A pair must make a convex, nearly planar quad: both triangles' normals within 60 degrees and
  // the quad's angles at the removed edge's ends below 170 degrees. Folded or re-entrant rhombi
  // give crossings whose four edges do not lie near one plane, which breaks the tracing and the
  // over/under alternation there.
  auto cornerAngle = [&](int f, int v) {
    const auto& t = mesh.faces[f];
    int i = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
    Vec3 p = mesh.V.row(v), a = mesh.V.row(t[(i + 1) % 3]), b = mesh.V.row(t[(i + 2) % 3]);
    Vec3 u = a - p, w = b - p;
    return std::atan2(u.cross(w).norm(), u.dot(w));
  };
  auto goodQuad = [&](int e, int f, int g) {
    if (normal[f].dot(normal[g]) < std::cos(kMaxPairDihedral * M_PI / 180.0)) return false;
    const double maxAngle = kMaxPairAngle * M_PI / 180.0;
    for (int v : topo.edges[e])
      if (cornerAngle(f, v) + cornerAngle(g, v) > maxAngle) return false;
    return true;
  };
  auto removable = [&](int e) { return valence[topo.edges[e][0]] > 3 && valence[topo.edges[e][1]] > 3; };
  auto makePair = [&](int f, int e) {
    int g = other(e, f);
    partner[f] = g;
    partner[g] = f;
    --valence[topo.edges[e][0]];
    --valence[topo.edges[e][1]];
    queue.push_back({f, g, edgeDir(e)});
  };
  // Picks the edge of unmatched face g (towards an unmatched neighbour) best aligned with dir.
  auto bestEdge = [&](int g, const Vec3* dir, double minAbsCos) {
    int best = -1;
    double bestScore = -1;
    for (int e : topo.faceEdges[g]) {
      int h = other(e, g);
      if (h < 0 || partner[h] >= 0 || !removable(e) || !goodQuad(e, g, h)) continue;
      double score;
      if (dir) {
        Vec3 d = *dir - dir->dot(normal[g]) * normal[g];
        if (d.norm() < 1e-12) continue;
        score = std::abs(d.normalized().dot(edgeDir(e)));
        if (score < minAbsCos) continue;
      } else {  // seed: the longest edge gives the squarest rhombus
        score = (mesh.V.row(topo.edges[e][1]) - mesh.V.row(topo.edges[e][0])).norm();
      }
      if (score > bestScore) bestScore = score, best = e;
    }
    return best;
  };
  for (int seed = 0; seed < nf; ++seed) {
    if (partner[seed] >= 0) continue;
    int e = bestEdge(seed, nullptr, 0);
    if (e < 0) continue;
    makePair(seed, e);
    while (!queue.empty()) {
      Pair p = queue.front();
      queue.pop_front();
      for (int f : {p.f0, p.f1}) {
        for (int fe : topo.faceEdges[f]) {
          int g = other(fe, f);
          if (g < 0 || partner[g] >= 0) continue;
          int ge = bestEdge(g, &p.dir, 0.8);
          if (ge >= 0) makePair(g, ge);
        }
      }
    }
  }
  // Augmenting paths of length 3: an unpaired t next to a pair (t1, t2) whose t2 touches another
  // unpaired t3 becomes the pairs (t, t1), (t2, t3): two fewer valence-3 face points.
  auto sharedEdge = [&](int f, int g) {
    for (int e : topo.faceEdges[f])
      if (other(e, f) == g) return e;
    return -1;
  };
  for (int t = 0; t < nf; ++t) {
    if (partner[t] >= 0) continue;
    bool done = false;
    for (int e1 : topo.faceEdges[t]) {
      int t1 = other(e1, t);
      if (t1 < 0 || partner[t1] < 0 || done) continue;
      int t2 = partner[t1];
      int e12 = sharedEdge(t1, t2);
      for (int e3 : topo.faceEdges[t2]) {
        int t3 = other(e3, t2);
        if (t3 < 0 || t3 == t || t3 == t1 || partner[t3] >= 0) continue;
        // Undo (t1, t2), then check both new pairs against the restored valences.
        ++valence[topo.edges[e12][0]];
        ++valence[topo.edges[e12][1]];
        bool ok = removable(e1) && goodQuad(e1, t, t1);
        if (ok) {
          --valence[topo.edges[e1][0]];
          --valence[topo.edges[e1][1]];
          ok = removable(e3) && goodQuad(e3, t2, t3);
          if (!ok) ++valence[topo.edges[e1][0]], ++valence[topo.edges[e1][1]];
        }
        if (!ok) {
          --valence[topo.edges[e12][0]];
          --valence[topo.edges[e12][1]];
          continue;
        }
        --valence[topo.edges[e3][0]];
        --valence[topo.edges[e3][1]];
        partner[t] = t1, partner[t1] = t, partner[t2] = t3, partner[t3] = t2;
        done = true;
        break;
      }
    }
  }
  return partner;
}

// Quad-dominant mesh from the pairing: each pair (a,b,c)+(b,a,x) -> quad (a,x,b,c).
PolygonMesh mergePairs(const PolygonMesh& tri, const EdgeTopology& topo,
                       const std::vector<int>& partner, int& unpaired) {
  PolygonMesh out;
  out.V = tri.V;
  unpaired = 0;
  for (size_t f = 0; f < tri.faces.size(); ++f) {
    int g = partner[f];
    if (g < 0) {
      out.faces.push_back(tri.faces[f]);
      ++unpaired;
      continue;
    }
    if (g < static_cast<int>(f)) continue;
    const auto& t = tri.faces[f];
    // Find the shared edge position i in f: (t[i], t[i+1]).
    for (int i = 0; i < 3; ++i) {
      int e = topo.faceEdges[f][i];
      const auto& ef = topo.edgeFaces[e];
      if (ef.size() == 2 && (ef[0] == g || ef[1] == g)) {
        int a = t[i], b = t[(i + 1) % 3], c = t[(i + 2) % 3];
        int x = -1;
        for (int v : tri.faces[g])
          if (v != a && v != b) x = v;
        out.faces.push_back({a, x, b, c});
        break;
      }
    }
  }
  return out;
}

// One Catmull-Clark-style split: every n-gon becomes n quads (corner, edge point, face point,
// previous edge point). New points are projected onto the target.
PolygonMesh quadSplit(const PolygonMesh& mesh, const auto_graph_detail::SurfaceProjector& proj,
                      double radius) {
  EdgeTopology topo = buildEdgeTopology(mesh);
  const int nv = static_cast<int>(mesh.V.rows());
  const int ne = static_cast<int>(topo.edges.size());
  const int nf = static_cast<int>(mesh.faces.size());
  std::vector<Vec3> faceNormal(nf);
  for (int f = 0; f < nf; ++f) faceNormal[f] = newellNormal(mesh, mesh.faces[f]).normalized();
  PolygonMesh out;
  out.V.resize(nv + ne + nf, 3);
  out.V.topRows(nv) = mesh.V;
  for (int e = 0; e < ne; ++e) {
    Vec3 m = 0.5 * (Vec3(mesh.V.row(topo.edges[e][0])) + Vec3(mesh.V.row(topo.edges[e][1])));
    Vec3 n = Vec3::Zero();
    for (int f : topo.edgeFaces[e]) n += faceNormal[f];
    out.V.row(nv + e) = proj.closestPointFacing(m, n, radius);
  }
  for (int f = 0; f < nf; ++f) {
    Vec3 c = Vec3::Zero();
    for (int v : mesh.faces[f]) c += mesh.V.row(v);
    c /= static_cast<double>(mesh.faces[f].size());
    out.V.row(nv + ne + f) = proj.closestPointFacing(c, faceNormal[f], radius);
  }
  for (int f = 0; f < nf; ++f) {
    const auto& face = mesh.faces[f];
    const int n = static_cast<int>(face.size());
    for (int i = 0; i < n; ++i) {
      int ei = nv + topo.faceEdges[f][i];
      int eprev = nv + topo.faceEdges[f][(i + n - 1) % n];
      out.faces.push_back({face[i], ei, nv + ne + f, eprev});
    }
  }
  return out;
}

// Closest point on a set of segments (the mesh boundary), brute force: boundaries are short.
struct BoundaryPolyline {
  std::vector<std::array<Vec3, 2>> segments;
  Vec3 closest(const Vec3& p) const {
    Vec3 best = p;
    double bestD = std::numeric_limits<double>::infinity();
    for (const auto& s : segments) {
      Vec3 d = s[1] - s[0];
      double len2 = d.squaredNorm();
      double t = len2 > 0 ? std::clamp((p - s[0]).dot(d) / len2, 0.0, 1.0) : 0.0;
      Vec3 q = s[0] + t * d;
      double dist = (q - p).squaredNorm();
      if (dist < bestD) bestD = dist, best = q;
    }
    return best;
  }
};

// Moves quad vertices towards per-quad best-fit squares (shape matching with scale).
void relaxQuadsTowardSquares(PolygonMesh& mesh, int iterations,
                             const auto_graph_detail::SurfaceProjector& proj, double radius) {
  if (iterations <= 0) return;
  EdgeTopology topo = buildEdgeTopology(mesh);
  const int nv = static_cast<int>(mesh.V.rows());
  std::vector<bool> boundary(nv, false), fixed(nv, false);
  std::vector<std::vector<int>> boundaryNbrs(nv);
  BoundaryPolyline polyline;
  for (size_t e = 0; e < topo.edges.size(); ++e) {
    if (topo.edgeFaces[e].size() != 1) continue;
    int a = topo.edges[e][0], b = topo.edges[e][1];
    boundary[a] = boundary[b] = true;
    boundaryNbrs[a].push_back(b);
    boundaryNbrs[b].push_back(a);
    polyline.segments.push_back({Vec3(mesh.V.row(a)), Vec3(mesh.V.row(b))});
  }
  for (int v = 0; v < nv; ++v) {
    if (!boundary[v]) continue;
    if (boundaryNbrs[v].size() != 2) {
      fixed[v] = true;
      continue;
    }
    Vec3 d0 = (Vec3(mesh.V.row(v)) - Vec3(mesh.V.row(boundaryNbrs[v][0]))).normalized();
    Vec3 d1 = (Vec3(mesh.V.row(boundaryNbrs[v][1])) - Vec3(mesh.V.row(v))).normalized();
    if (d0.dot(d1) < std::cos(30.0 * M_PI / 180.0)) fixed[v] = true;  // a corner of the boundary
  }
  const std::complex<double> rot[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  Eigen::MatrixX3d sum(nv, 3), vertexNormal(nv, 3);
  std::vector<int> count(nv);
  for (int it = 0; it < iterations; ++it) {
    sum.setZero();
    vertexNormal.setZero();
    std::fill(count.begin(), count.end(), 0);
    for (const auto& q : mesh.faces) {
      Vec3 n = newellNormal(mesh, q);
      for (int v : q) vertexNormal.row(v) += n.transpose();
    }
    for (const auto& q : mesh.faces) {
      if (q.size() != 4) continue;
      Vec3 p[4];
      for (int k = 0; k < 4; ++k) p[k] = mesh.V.row(q[k]);
      Vec3 c = 0.25 * (p[0] + p[1] + p[2] + p[3]);
      Vec3 n = (p[2] - p[0]).cross(p[3] - p[1]);
      if (n.norm() < 1e-300) continue;
      n.normalize();
      Vec3 e1 = (p[0] - c) - (p[0] - c).dot(n) * n;
      if (e1.norm() < 1e-300) continue;
      e1.normalize();
      Vec3 e2 = n.cross(e1);
      std::complex<double> w(0, 0);
      for (int k = 0; k < 4; ++k)
        w += std::complex<double>((p[k] - c).dot(e1), (p[k] - c).dot(e2)) * std::conj(rot[k]);
      w *= 0.25;
      for (int k = 0; k < 4; ++k) {
        std::complex<double> z = rot[k] * w;
        sum.row(q[k]) += (c + z.real() * e1 + z.imag() * e2).transpose();
        ++count[q[k]];
      }
    }
    for (int v = 0; v < nv; ++v) {
      if (fixed[v] || count[v] == 0) continue;
      Vec3 target = sum.row(v) / count[v];
      Vec3 p = mesh.V.row(v);
      p += 0.7 * (target - p);
      mesh.V.row(v) = boundary[v] ? polyline.closest(p)
                                  : proj.closestPointFacing(p, vertexNormal.row(v).transpose(), radius);
    }
  }
}

// ---------------------------------------------------------------------------------------------

// Singular: vertices of irregular valence and faces of irregular size (both are holes of the
// weave). The defect sum weighs a face's (regularFace - size) by regularInterior / regularFace,
// so that it equals regularInterior * chi for any polygon mesh (Euler).
void fillBaseStats(const PolygonMesh& mesh, const EdgeTopology& topo, int regularInterior,
                   int regularBoundary, AutoGraphStats& s) {
  std::vector<int> valence;
  std::vector<bool> onBoundary;
  polygonMeshValences(mesh, valence, onBoundary);
  s.baseVertices = static_cast<int>(mesh.V.rows());
  s.baseEdges = static_cast<int>(topo.edges.size());
  s.baseFaces = static_cast<int>(mesh.faces.size());
  s.eulerCharacteristic = s.baseVertices - s.baseEdges + s.baseFaces;
  s.singularities = 0;
  s.interiorSingularities = 0;
  s.valenceDefectSum = 0;
  s.interiorValenceHistogram.assign(1, 0);
  s.boundaryValenceHistogram.assign(1, 0);
  for (int v = 0; v < s.baseVertices; ++v) {
    auto& hist = onBoundary[v] ? s.boundaryValenceHistogram : s.interiorValenceHistogram;
    if (static_cast<int>(hist.size()) <= valence[v]) hist.resize(valence[v] + 1, 0);
    ++hist[valence[v]];
    int regular = onBoundary[v] ? regularBoundary : regularInterior;
    if (valence[v] != regular) ++s.singularities;
    if (valence[v] != regular && !onBoundary[v]) ++s.interiorSingularities;
    s.valenceDefectSum += regular - valence[v];
  }
  const int regularFace = regularInterior == 6 ? 3 : 4;
  s.irregularFaces = 0;
  for (const auto& f : mesh.faces) {
    const int size = static_cast<int>(f.size());
    if (size == regularFace) continue;
    ++s.singularities;
    ++s.interiorSingularities;
    ++s.irregularFaces;
    s.valenceDefectSum += (regularFace - size) * regularInterior / regularFace;
  }
  // Boundary loops: components of the boundary-edge graph.
  UnionFind uf(mesh.V.rows());
  std::unordered_set<int> bverts;
  for (size_t e = 0; e < topo.edges.size(); ++e) {
    if (topo.edgeFaces[e].size() != 1) continue;
    uf.unite(topo.edges[e][0], topo.edges[e][1]);
    bverts.insert(topo.edges[e][0]);
    bverts.insert(topo.edges[e][1]);
  }
  std::unordered_set<int> loops;
  for (int v : bverts) loops.insert(uf.find(v));
  s.boundaryLoops = static_cast<int>(loops.size());
}

// Valence-4 medial nodes whose four edges' best-fit plane (the plane RibbonNetwork orders them in)
// is tilted by more than 45 degrees from the base mesh there. Node i belongs to topology edge i.
int countDistortedCrossings(const PolygonMesh& base, const WeaveGraph& medial) {
  EdgeTopology topo = buildEdgeTopology(base);
  std::vector<Vec3> faceNormal(base.faces.size());
  for (size_t f = 0; f < base.faces.size(); ++f) {
    const auto& face = base.faces[f];
    Vec3 c = Vec3::Zero(), n = Vec3::Zero();
    for (int v : face) c += base.V.row(v);
    c /= static_cast<double>(face.size());
    for (size_t i = 0; i < face.size(); ++i)
      n += (Vec3(base.V.row(face[i])) - c).cross(Vec3(base.V.row(face[(i + 1) % face.size()])) - c);
    faceNormal[f] = n.norm() > 0 ? Vec3(n.normalized()) : Vec3::Zero();
  }
  std::vector<std::vector<int>> nbrs(medial.nodes.size());
  for (const auto& e : medial.edges) nbrs[e[0]].push_back(e[1]), nbrs[e[1]].push_back(e[0]);
  int count = 0;
  for (size_t i = 0; i < medial.nodes.size() && i < topo.edges.size(); ++i) {
    if (nbrs[i].size() != 4) continue;
    Vec3 u[4], mean = Vec3::Zero();
    for (int k = 0; k < 4; ++k) {
      u[k] = (medial.nodes[nbrs[i][k]] - medial.nodes[i]).normalized();
      mean += 0.25 * u[k];
    }
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& x : u) C += (x - mean) * (x - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Vec3 fit = es.eigenvectors().col(0), surf = Vec3::Zero();
    for (int f : topo.edgeFaces[i]) surf += faceNormal[f];
    if (surf.norm() == 0 || std::abs(fit.dot(surf.normalized())) < std::cos(45.0 * M_PI / 180.0)) ++count;
  }
  return count;
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

double medianEdge(const WeaveGraph& g) {
  std::vector<double> len;
  len.reserve(g.edges.size());
  for (const auto& e : g.edges) len.push_back((g.nodes[e[0]] - g.nodes[e[1]]).norm());
  if (len.empty()) return 0;
  std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
  return len[len.size() / 2];
}

}  // namespace

WeavePattern parseWeavePattern(const std::string& text, const std::string& flag) {
  if (text == "triaxial") return WeavePattern::Triaxial;
  if (text == "biaxial") return WeavePattern::Biaxial;
  throw InputError(flag + ": expected 'triaxial' or 'biaxial', got '" + text + "'");
}

const char* weavePatternName(WeavePattern pattern) {
  return pattern == WeavePattern::Biaxial ? "biaxial" : "triaxial";
}

void polygonMeshValences(const PolygonMesh& mesh, std::vector<int>& valence,
                         std::vector<bool>& onBoundary) {
  EdgeTopology topo = buildEdgeTopology(mesh);
  valence.assign(static_cast<size_t>(mesh.V.rows()), 0);
  onBoundary.assign(static_cast<size_t>(mesh.V.rows()), false);
  for (size_t e = 0; e < topo.edges.size(); ++e) {
    for (int v : topo.edges[e]) {
      ++valence[v];
      if (topo.edgeFaces[e].size() == 1) onBoundary[v] = true;
    }
  }
}

WeaveGraph medialGraph(const PolygonMesh& mesh, std::vector<std::array<int, 2>>* edgeVertices) {
  EdgeTopology topo = buildEdgeTopology(mesh);
  WeaveGraph g;
  g.nodes.reserve(topo.edges.size());
  for (const auto& e : topo.edges)
    g.nodes.push_back(0.5 * (Vec3(mesh.V.row(e[0])) + Vec3(mesh.V.row(e[1]))));
  std::unordered_set<std::uint64_t> seen;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& fe = topo.faceEdges[f];
    const size_t n = fe.size();
    for (size_t i = 0; i < n; ++i) {
      int a = fe[i], b = fe[(i + 1) % n];
      if (a == b || !seen.insert(edgeKey(a, b)).second) continue;
      g.edges.push_back({a, b});
    }
  }
  if (edgeVertices) *edgeVertices = topo.edges;
  return g;
}

namespace {

// Per vertex of hierarchy level `level`, one of the N directions of a smooth N-direction field.
// The direction field (Knöppel et al., weft/graph/direction_field.hpp) on the fine mesh with the
// user's alignment and placed singularities, restricted to hierarchy level `level`; also the
// conformal lattice scale on every level.
std::vector<Vec3> fieldDirections(const TriangleMesh& fine, graph::FieldHierarchy& hierarchy, int N,
                                  int level, const AutoGraphOptions& options, int& fieldSingularities) {
  DirectionFieldOptions dopt = options.field;
  dopt.N = N;
  DirectionField field = computeDirectionField(fine, dopt);
  fieldSingularities = static_cast<int>(field.singularities.size());
  if (options.conformalScale > 0) {
    graph::LatticeScaleOptions sopt;
    sopt.strength = options.conformalScale;
    hierarchy.levels[0].relScale = graph::conformalLatticeScale(fine, field.singularities, N, sopt);
    for (size_t l = 0; l + 1 < hierarchy.levels.size(); ++l) {  // area-weighted restriction
      const graph::FieldGraph& g = hierarchy.levels[l];
      graph::FieldGraph& c = hierarchy.levels[l + 1];
      c.relScale.assign(static_cast<size_t>(c.size()), 0.0);
      for (int i = 0; i < g.size(); ++i) c.relScale[hierarchy.parent[l][i]] += g.area[i] * g.relScale[i];
      for (int p = 0; p < c.size(); ++p) c.relScale[p] /= std::max(c.area[p], 1e-300);
    }
  }
  return graph::restrictDirections(hierarchy, field.dir, N, 0)[level];
}

// Field-aligned base mesh (src/graph/): refine the target to ~fieldResolution edges per lattice
// edge, direction field, position field, lattice extraction, projection onto the target.
PolygonMesh fieldAlignedBase(const TriangleMesh& target, const AutoGraphOptions& options, double L,
                             TriangleMesh& oriented, AutoGraphStats& stats,
                             std::unique_ptr<auto_graph_detail::SurfaceProjector>& projector) {
  using Clock = std::chrono::steady_clock;
  const std::string& source = options.sourceName;
  const bool biaxial = options.pattern == WeavePattern::Biaxial;
  const int N = biaxial ? 4 : 6;
  // Lattice edge: triangles of side L; quads of side L / sqrt 2 (graph edges ~ L/2 for both).
  const double s = biaxial ? L / std::sqrt(2.0) : L;
  const auto tr = Clock::now();
  const double maxEdge = s / std::max(2, options.fieldResolution) * 1.5;
  TriangleMesh fine = auto_graph_detail::refineLongEdges(target, maxEdge, source, &oriented);
  stats.remeshSeconds = std::chrono::duration<double>(Clock::now() - tr).count();
  stats.remeshedVertices = static_cast<int>(fine.V.rows());
  stats.remeshedFaces = static_cast<int>(fine.F.rows());
  {
    PolygonMesh finePoly = toPolygonMesh(fine);
    requireSingleManifoldComponent(finePoly, buildEdgeTopology(finePoly), source);
  }
  const auto tf = Clock::now();
  graph::FieldHierarchy hierarchy = graph::buildHierarchy(graph::buildFieldGraph(fine));
  // Targets much finer than needed: the field and the extraction run on the hierarchy level of
  // about fieldResolution edges per lattice edge.
  const int level = graph::levelForEdgeLength(hierarchy, s / std::max(2, options.fieldResolution));
  const graph::FieldGraph& work = hierarchy.levels[level];
  stats.fieldVertices = work.size();
  std::vector<Vec3> q = fieldDirections(fine, hierarchy, N, level, options, stats.fieldSingularities);
  graph::PositionFieldOptions popt;
  popt.N = N;
  popt.scale = s;
  std::vector<Vec3> o = graph::solvePositionField(hierarchy, graph::restrictDirections(hierarchy, q, N, level),
                                                  popt, level);
  stats.fieldSeconds = std::chrono::duration<double>(Clock::now() - tf).count();
  std::vector<bool> onBoundary(static_cast<size_t>(fine.V.rows()), false);
  bool closed = true;
  {
    std::unordered_map<std::uint64_t, int> count;
    for (Eigen::Index f = 0; f < fine.F.rows(); ++f)
      for (int k = 0; k < 3; ++k) ++count[edgeKey(fine.F(f, k), fine.F(f, (k + 1) % 3))];
    for (auto& [key, c] : count)
      if (c == 1) {
        onBoundary[key >> 32] = onBoundary[key & 0xffffffffu] = true;
        closed = false;
      }
  }
  for (int l = 0; l < level; ++l) {  // a coarse vertex is on the boundary if a child is
    std::vector<bool> up(static_cast<size_t>(hierarchy.levels[l + 1].size()), false);
    for (size_t i = 0; i < onBoundary.size(); ++i)
      if (onBoundary[i]) up[hierarchy.parent[l][i]] = true;
    onBoundary = std::move(up);
  }
  graph::LatticeExtractionOptions eopt;
  eopt.N = N;
  eopt.scale = s;
  eopt.closedTarget = closed;
  std::vector<Vec3> normals;
  graph::LatticeExtractionStats es;
  PolygonMesh base = graph::extractLatticeMesh(work, q, o, onBoundary, eopt, &normals, &es);
  stats.filledHoles = es.holesFilled;
  stats.droppedFaces = es.droppedFaces;
  if (base.faces.size() < 4)
    throw InputError(source, 0, "the field-aligned mesh at spacing " + fmt(L) +
                                    " has fewer than 4 faces; use a smaller spacing");
  projector = std::make_unique<auto_graph_detail::SurfaceProjector>(oriented);
  for (Eigen::Index v = 0; v < base.V.rows(); ++v)
    base.V.row(v) = projector->closestPointFacing(base.V.row(v).transpose(), normals[v], L).transpose();
  // Tangential relaxation (half-way to the neighbours' mean, in the tangent plane, then back
  // onto the target): evens out the lattice's rounding and the averaged cluster positions, which
  // otherwise leave crossings whose four edges are far from one plane. Boundary vertices stay.
  {
    EdgeTopology topo = buildEdgeTopology(base);
    const int nv = static_cast<int>(base.V.rows());
    std::vector<std::vector<int>> nbrs(nv);
    std::vector<bool> boundary(nv, false);
    for (size_t e = 0; e < topo.edges.size(); ++e) {
      int a = topo.edges[e][0], b = topo.edges[e][1];
      nbrs[a].push_back(b), nbrs[b].push_back(a);
      if (topo.edgeFaces[e].size() == 1) boundary[a] = boundary[b] = true;
    }
    for (int it = 0; it < options.fieldRelaxIterations; ++it) {
      Eigen::MatrixX3d next = base.V;
      for (int v = 0; v < nv; ++v) {
        if (boundary[v] || nbrs[v].empty()) continue;
        Vec3 mean = Vec3::Zero();
        for (int w : nbrs[v]) mean += base.V.row(w).transpose();
        mean /= static_cast<double>(nbrs[v].size());
        const Vec3 p = base.V.row(v).transpose(), n = normals[v];
        Vec3 d = mean - p;
        d -= d.dot(n) * n;
        next.row(v) = projector->closestPointFacing(p + 0.5 * d, n, L).transpose();
      }
      base.V = next;
    }
  }
  return base;
}

AutoGraphResult generateOnce(const TriangleMesh& target, const AutoGraphOptions& options, double L) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const std::string& source = options.sourceName;
  if (!(L > 0) || !std::isfinite(L))
    throw InputError("--spacing: must be a positive length, got " + fmt(L));
  const double diag = boundingBoxDiagonal(target.V);
  if (L > 0.5 * diag)
    throw InputError("--spacing: " + fmt(L) + " is more than half the target's bounding-box diagonal (" +
                     fmt(diag) + "); use a smaller spacing");
  const bool biaxial = options.pattern == WeavePattern::Biaxial;
  const double remeshLength = biaxial ? std::sqrt(2.0) * L : L;
  // Estimated crossings: an equilateral mesh of edge l has ~ 4A/(sqrt3 l^2) triangles and 1.5 edges
  // per triangle; the biaxial quad split has ~4 edges per original triangle.
  const double area = triangleArea(target);
  const double triangles = 4.0 * area / (std::sqrt(3.0) * remeshLength * remeshLength);
  const double crossings = triangles * (biaxial ? 4.0 : 1.5);
  if (crossings > static_cast<double>(options.maxCrossings))
    throw InputError("--spacing: " + fmt(L) + " would give about " +
                     std::to_string(static_cast<long>(crossings)) + " crossings (limit " +
                     std::to_string(options.maxCrossings) + "); use a larger spacing");

  AutoGraphResult result;
  AutoGraphStats& stats = result.stats;
  stats.spacing = L;
  TriangleMesh oriented;
  std::unique_ptr<auto_graph_detail::SurfaceProjector> projector;
  if (options.method == GraphMethod::FieldAligned) {
    result.base = fieldAlignedBase(target, options, L, oriented, stats, projector);
    if (biaxial) fillBaseStats(result.base, buildEdgeTopology(result.base), 4, 3, stats);
    else fillBaseStats(result.base, buildEdgeTopology(result.base), 6, 4, stats);
  } else {
    const auto tr = Clock::now();
    TriangleMesh remeshed = auto_graph_detail::remeshIsotropic(
        target, remeshLength, std::max(1, options.remeshIterations), source, &oriented);
    stats.remeshSeconds = std::chrono::duration<double>(Clock::now() - tr).count();
    stats.remeshedVertices = static_cast<int>(remeshed.V.rows());
    stats.remeshedFaces = static_cast<int>(remeshed.F.rows());
    if (remeshed.F.rows() < 4)
      throw InputError(source, 0, "remeshing at spacing " + fmt(L) +
                                      " left fewer than 4 triangles; use a smaller spacing");
    PolygonMesh tri = toPolygonMesh(remeshed);
    EdgeTopology triTopo = buildEdgeTopology(tri);
    requireSingleManifoldComponent(tri, triTopo, source);
    projector = std::make_unique<auto_graph_detail::SurfaceProjector>(oriented);
    if (!biaxial) {
      result.base = std::move(tri);
      fillBaseStats(result.base, triTopo, 6, 4, stats);
    } else {
      std::vector<int> partner = pairTriangles(tri, triTopo);
      PolygonMesh quadDominant = mergePairs(tri, triTopo, partner, stats.unpairedTriangles);
      result.base = quadSplit(quadDominant, *projector, remeshLength);
      relaxQuadsTowardSquares(result.base, options.quadRelaxIterations, *projector, remeshLength);
      fillBaseStats(result.base, buildEdgeTopology(result.base), 4, 3, stats);
    }
  }

  WeaveGraph graph = medialGraph(result.base);
  {
    EdgeTopology baseTopo = buildEdgeTopology(result.base);  // node i <-> edge i (medialGraph)
    std::vector<Vec3> faceNormal(result.base.faces.size());
    for (size_t f = 0; f < faceNormal.size(); ++f)
      faceNormal[f] = newellNormal(result.base, result.base.faces[f]).normalized();
    for (size_t i = 0; i < graph.nodes.size(); ++i) {
      Vec3 n = Vec3::Zero();
      for (int f : baseTopo.edgeFaces[i]) n += faceNormal[f];
      Vec3& p = graph.nodes[i];
      Vec3 q = projector->closestPointFacing(p, n, remeshLength);
      stats.maxProjectionDistance = std::max(stats.maxProjectionDistance, (q - p).norm());
      p = q;
    }
  }
  stats.distortedCrossings = countDistortedCrossings(result.base, graph);
  const std::string graphName = source + " (generated " + weavePatternName(options.pattern) + " graph)";
  validateAndMergeGraph(graph, graphName);
  std::vector<int> valence(graph.nodes.size(), 0);
  for (const auto& e : graph.edges) ++valence[e[0]], ++valence[e[1]];
  for (size_t v = 0; v < valence.size(); ++v)
    if (valence[v] != 2 && valence[v] != 4)
      throw InputError(source, 0, "the generated graph has a node of valence " + std::to_string(valence[v]) +
                                      " (the surface is too thin or folded at this spacing); try another --spacing");
  RibbonNetwork net = RibbonNetwork::build(graph, graphName);
  RibbonNetworkStats rs = net.stats(20);
  stats.crossings = rs.crossings;
  stats.ribbons = rs.ribbons;
  stats.closedRibbons = rs.closedRibbons;
  stats.openRibbons = rs.openRibbons;
  stats.overUnderConflicts = rs.conflicts;
  stats.medianGraphEdge = medianEdge(graph);
  result.graph = std::move(graph);
  stats.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace

double spacingForCrossings(const TriangleMesh& target, WeavePattern pattern, long crossings) {
  // Triaxial: a triangle lattice of side L has A / (sqrt3/2 L^2) vertices and 3 edges per vertex.
  // Biaxial: quads of side L / sqrt2 have 2 edges per vertex: crossings = 4 A / L^2.
  const double area = triangleArea(target);
  const double c = static_cast<double>(std::max(1L, crossings));
  return pattern == WeavePattern::Biaxial ? std::sqrt(4.0 * area / c) : std::sqrt(2.0 * std::sqrt(3.0) * area / c);
}

namespace {

// Field-aligned: the lattice between the field's singularities fits only at some spacings (the
// lattice vector from one singularity to the next must be integral); elsewhere the position field
// adds dislocations (5-7 pairs). Spacings within a few percent are tried and the one with the
// fewest singular holes inside the surface is kept (stopping at the field's own count).
AutoGraphResult refineSpacing(const TriangleMesh& target, const AutoGraphOptions& options, AutoGraphResult first,
                              std::chrono::steady_clock::time_point t0) {
  AutoGraphResult best = std::move(first);
  if (options.method == GraphMethod::FieldAligned) {
    const double L = best.stats.spacing;
    const double factors[] = {0.985, 1.015, 0.97, 1.03, 0.955, 1.045};
    const int rounds = best.stats.spacingRounds;
    int tried = 1;
    for (double f : factors) {
      if (tried >= options.fieldSpacingTrials || best.stats.interiorSingularities <= best.stats.fieldSingularities)
        break;
      AutoGraphResult r;
      try {
        r = generateOnce(target, options, L * f);
      } catch (const InputError&) {
        continue;
      }
      ++tried;
      // With --crossings, stay within 5 % of the target (the trials change the count ~ 1/f^2).
      if (options.targetCrossings > 0 &&
          std::abs(static_cast<double>(r.stats.crossings) / options.targetCrossings - 1.0) > 0.05)
        continue;
      if (r.stats.interiorSingularities < best.stats.interiorSingularities) best = std::move(r);
    }
    best.stats.spacingRounds = rounds + tried - 1;
  }
  best.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return best;
}

}  // namespace

AutoGraphResult generateWeaveGraph(const TriangleMesh& target, const AutoGraphOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  if (target.F.rows() == 0 || target.V.rows() < 3)
    throw InputError(options.sourceName, 0, "the target has no faces");
  if (options.targetCrossings <= 0) return refineSpacing(target, options, generateOnce(target, options, options.spacing), t0);
  if (options.targetCrossings > options.maxCrossings)
    throw InputError("--crossings: " + std::to_string(options.targetCrossings) + " is above the limit of " +
                     std::to_string(options.maxCrossings));
  double L = spacingForCrossings(target, options.pattern, options.targetCrossings);
  const double diag = boundingBoxDiagonal(target.V);
  L = std::min(L, 0.5 * diag);
  AutoGraphResult best = generateOnce(target, options, L);
  int rounds = 1;
  auto relErr = [&](const AutoGraphResult& r) {
    return std::abs(static_cast<double>(r.stats.crossings) / options.targetCrossings - 1.0);
  };
  for (int k = 0; k < 2 && relErr(best) > 0.03 && best.stats.crossings > 0; ++k) {
    L = std::min(0.5 * diag, L * std::sqrt(static_cast<double>(best.stats.crossings) / options.targetCrossings));
    AutoGraphResult r = generateOnce(target, options, L);
    ++rounds;
    if (relErr(r) < relErr(best)) best = std::move(r);
  }
  best.stats.spacingRounds = rounds;
  return refineSpacing(target, options, std::move(best), t0);
}

}  // namespace weft
