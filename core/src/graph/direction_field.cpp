// Globally optimal N-direction fields (Knöppel et al. 2013), vertex-based; see the header for the
// model and docs/graph_field.md for the derivation of the index and of the singularity placement.
// Complex numbers are stored as real pairs so the systems go through sim::SymmetricSolver
// (supernodal LL^T, AMD): the Hermitian energy u^H A u becomes x^T H x with 2x2 blocks, -w R(N rho) off the
// diagonal, R a rotation.
#include "weft/graph/direction_field.hpp"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "weft/errors.hpp"
#include "graph/mesh_decimation.hpp"
#include "weft/sim/equilibrium.hpp"
#include "weft/surface_query.hpp"

namespace weft {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrapAngle(double a) {  // to (-pi, pi]
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0) a += 2.0 * kPi;
  return a - kPi;
}

// Per-vertex frames, edges with their transport angle and weight, faces with their half-edges.
struct FieldGeometry {
  int nV = 0, nF = 0;
  std::vector<Eigen::Vector3d> normal, e1, e2;
  std::vector<double> area;  // lumped vertex area
  struct Edge {
    int i, j;           // i < j
    double rho;         // transport angle i -> j
    double w;           // cotangent weight (clamped > 0)
    int faces = 0;      // incident faces
  };
  std::vector<Edge> edges;
  std::vector<std::array<int, 3>> faceEdge;   // edge of side (a, b), (b, c), (c, a)
  std::vector<std::array<int, 3>> faceSign;   // +1 if the side runs i -> j
  std::vector<double> holonomy;               // per face, wrapped to (-pi, pi]
  std::vector<double> faceArea;
  std::vector<bool> boundaryVertex;
  std::vector<Eigen::Vector3d> boundaryTangent;  // sum of the unit boundary edges (face orientation)
  double diagonal = 1.0;
  int eulerCharacteristic = 0;

  double angleAt(int v, const Eigen::Vector3d& d) const { return std::atan2(d.dot(e2[v]), d.dot(e1[v])); }
  double transport(int f, int side) const {  // angle of side's half-edge transport
    const Edge& e = edges[faceEdge[f][side]];
    return faceSign[f][side] > 0 ? e.rho : -e.rho;
  }
};

FieldGeometry buildGeometry(const TriangleMesh& mesh) {
  FieldGeometry g;
  g.nV = int(mesh.V.rows());
  g.nF = int(mesh.F.rows());
  if (g.nF == 0 || g.nV < 3) throw InputError("direction field: the target mesh has no faces");
  const auto P = [&](int v) -> Eigen::Vector3d { return mesh.V.row(v).transpose(); };
  g.diagonal = std::max(boundingBoxDiagonal(mesh.V), 1e-300);

  g.normal.assign(g.nV, Eigen::Vector3d::Zero());
  g.area.assign(g.nV, 0.0);
  g.faceArea.assign(g.nF, 0.0);
  for (int f = 0; f < g.nF; ++f) {
    const int v[3] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    const Eigen::Vector3d n = (P(v[1]) - P(v[0])).cross(P(v[2]) - P(v[0]));
    const double a2 = n.norm();
    g.faceArea[f] = 0.5 * a2;
    if (a2 <= 0) continue;
    for (int c = 0; c < 3; ++c) {  // angle-weighted normals
      const Eigen::Vector3d x = P(v[(c + 1) % 3]) - P(v[c]), y = P(v[(c + 2) % 3]) - P(v[c]);
      const double ang = std::atan2(x.cross(y).norm(), x.dot(y));
      g.normal[v[c]] += ang * n / a2;
      g.area[v[c]] += a2 / 6.0;
    }
  }
  double meanArea = 0;
  for (double a : g.area) meanArea += a;
  meanArea = std::max(meanArea / g.nV, 1e-300);
  g.e1.resize(g.nV);
  g.e2.resize(g.nV);
  for (int v = 0; v < g.nV; ++v) {
    if (g.normal[v].norm() < 1e-300) g.normal[v] = Eigen::Vector3d::UnitZ();
    g.normal[v].normalize();
    g.area[v] = std::max(g.area[v], 1e-6 * meanArea);  // isolated vertices stay regular
    const Eigen::Vector3d& n = g.normal[v];
    Eigen::Vector3d a = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    g.e1[v] = (a - a.dot(n) * n).normalized();
    g.e2[v] = n.cross(g.e1[v]);
  }

  // Edges: sort the half-edges by their vertex pair.
  std::vector<std::pair<std::pair<int, int>, int>> half;  // ((min, max), 3 f + side)
  half.reserve(3 * size_t(g.nF));
  for (int f = 0; f < g.nF; ++f)
    for (int s = 0; s < 3; ++s) {
      const int a = mesh.F(f, s), b = mesh.F(f, (s + 1) % 3);
      half.push_back({{std::min(a, b), std::max(a, b)}, 3 * f + s});
    }
  std::sort(half.begin(), half.end());
  g.faceEdge.assign(g.nF, {0, 0, 0});
  g.faceSign.assign(g.nF, {1, 1, 1});
  for (size_t h = 0; h < half.size();) {
    size_t h2 = h;
    while (h2 < half.size() && half[h2].first == half[h].first) ++h2;
    FieldGeometry::Edge e;
    e.i = half[h].first.first;
    e.j = half[h].first.second;
    e.faces = int(h2 - h);
    double cot = 0;
    for (size_t k = h; k < h2; ++k) {
      const int f = half[k].second / 3, s = half[k].second % 3;
      g.faceEdge[f][s] = int(g.edges.size());
      g.faceSign[f][s] = mesh.F(f, s) == e.i ? 1 : -1;
      const int o = mesh.F(f, (s + 2) % 3);
      const Eigen::Vector3d x = P(e.i) - P(o), y = P(e.j) - P(o);
      const double cr = x.cross(y).norm();
      cot += cr > 0 ? x.dot(y) / cr : 0.0;
    }
    e.w = std::clamp(0.5 * cot, 1e-3, 1e3);
    const Eigen::Vector3d d = P(e.j) - P(e.i);
    e.rho = wrapAngle(g.angleAt(e.j, d) - g.angleAt(e.i, d));  // theta_ji + pi - theta_ij
    g.edges.push_back(e);
    h = h2;
  }

  g.holonomy.resize(g.nF);
  for (int f = 0; f < g.nF; ++f) g.holonomy[f] = wrapAngle(g.transport(f, 0) + g.transport(f, 1) + g.transport(f, 2));

  g.boundaryVertex.assign(g.nV, false);
  g.boundaryTangent.assign(g.nV, Eigen::Vector3d::Zero());
  std::vector<bool> used(g.nV, false);
  for (int f = 0; f < g.nF; ++f)
    for (int s = 0; s < 3; ++s) {
      const int a = mesh.F(f, s), b = mesh.F(f, (s + 1) % 3);
      used[a] = true;
      if (g.edges[g.faceEdge[f][s]].faces != 1) continue;
      g.boundaryVertex[a] = g.boundaryVertex[b] = true;
      const Eigen::Vector3d t = (P(b) - P(a)).normalized();
      g.boundaryTangent[a] += t;
      g.boundaryTangent[b] += t;
    }
  int usedV = 0;
  for (bool u : used) usedV += u;
  g.eulerCharacteristic = usedV - int(g.edges.size()) + g.nF;
  return g;
}

// Real 2n x 2n form of the Hermitian energy matrix for per-edge transport angles N * rho (upper
// triangle, as SymmetricSolver expects), plus shift * M on the diagonal.
Eigen::SparseMatrix<double> energyMatrix(const FieldGeometry& g, int N, const std::vector<double>& rho,
                                         double shift) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(g.edges.size() * 6 + 2 * g.nV);
  std::vector<double> diag(g.nV, 0.0);
  for (size_t k = 0; k < g.edges.size(); ++k) {
    const auto& e = g.edges[k];
    diag[e.i] += e.w;
    diag[e.j] += e.w;
    // block (j, i) = -w R, R = [[c, -s], [s, c]]; the upper triangle holds block (i, j) = -w R^T
    // (i < j): rows 2i.., columns 2j..
    const double c = std::cos(N * rho[k]), s = std::sin(N * rho[k]);
    t.emplace_back(2 * e.i, 2 * e.j, -e.w * c);
    t.emplace_back(2 * e.i, 2 * e.j + 1, -e.w * s);
    t.emplace_back(2 * e.i + 1, 2 * e.j, e.w * s);
    t.emplace_back(2 * e.i + 1, 2 * e.j + 1, -e.w * c);
  }
  for (int v = 0; v < g.nV; ++v) {
    t.emplace_back(2 * v, 2 * v, diag[v] + shift * g.area[v]);
    t.emplace_back(2 * v + 1, 2 * v + 1, diag[v] + shift * g.area[v]);
  }
  Eigen::SparseMatrix<double> H(2 * g.nV, 2 * g.nV);
  H.setFromTriplets(t.begin(), t.end());
  return H;
}

std::vector<double> edgeRho(const FieldGeometry& g) {
  std::vector<double> rho(g.edges.size());
  for (size_t k = 0; k < rho.size(); ++k) rho[k] = g.edges[k].rho;
  return rho;
}

// Field angles psi_i = arg u_i (N times a direction's angle).
double energyOf(const FieldGeometry& g, int N, const std::vector<double>& psi) {
  double E = 0;
  for (const auto& e : g.edges) {
    const double d = psi[e.j] - psi[e.i] - N * e.rho;
    E += e.w * 2.0 * (1.0 - std::cos(d));  // |e^{i psi_j} - e^{i (psi_i + N rho)}|^2
  }
  return E;
}

std::vector<FieldSingularity> singularitiesOf(const FieldGeometry& g, const TriangleMesh& mesh, int N,
                                              const std::vector<double>& psi) {
  std::vector<FieldSingularity> out;
  for (int f = 0; f < g.nF; ++f) {
    double sum = N * g.holonomy[f];
    for (int s = 0; s < 3; ++s) {
      const int a = mesh.F(f, s), b = mesh.F(f, (s + 1) % 3);
      sum += wrapAngle(psi[b] - psi[a] - N * g.transport(f, s));
    }
    const int index = int(std::lround(sum / (2.0 * kPi)));
    if (index == 0) continue;
    FieldSingularity sg;
    sg.face = f;
    sg.index = index;
    sg.position = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3.0;
    out.push_back(sg);
  }
  return out;
}

// Connection correction for placed singularities: per-edge angles phi (added to rho) whose face
// sums are 2 pi k / N at the chosen faces minus a smooth distribution of the same total (closed
// meshes: proportional to the curvature when the signs agree, else to the area; open meshes:
// none, the boundary absorbs it). phi = D^T x with D D^T x = b (D: faces x edges, signed).
std::vector<double> placedCorrection(const FieldGeometry& g, const TriangleMesh& mesh, int N,
                                     const std::vector<PlacedSingularity>& placed) {
  std::vector<double> b(g.nF, 0.0);
  double total = 0;
  for (const auto& p : placed) {
    int best = 0;
    double bestD = 1e300;
    for (int f = 0; f < g.nF; ++f) {
      const Eigen::Vector3d c =
          (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3.0;
      const double d = (c - p.position).squaredNorm();
      if (d < bestD) bestD = d, best = f;
    }
    const double k = double(N - p.valence);
    b[best] += 2.0 * kPi * k / N;
    total += 2.0 * kPi * k / N;
  }
  bool closed = true;
  for (const auto& e : g.edges) closed = closed && e.faces == 2;
  if (closed && total != 0.0) {
    const double curvature = 2.0 * kPi * g.eulerCharacteristic;
    double areaSum = 0;
    for (double a : g.faceArea) areaSum += a;
    for (int f = 0; f < g.nF; ++f)
      b[f] -= curvature * total > 0 ? g.holonomy[f] * total / curvature : total * g.faceArea[f] / areaSum;
  }
  std::vector<Eigen::Triplet<double>> t;
  for (int f = 0; f < g.nF; ++f) t.emplace_back(f, f, 3.0 + 1e-9);
  // off-diagonal: -1 for each interior edge between two faces (opposite orientations)
  std::vector<std::array<int, 2>> edgeFaces(g.edges.size(), {-1, -1});
  for (int f = 0; f < g.nF; ++f)
    for (int s = 0; s < 3; ++s) {
      auto& ef = edgeFaces[g.faceEdge[f][s]];
      (ef[0] < 0 ? ef[0] : ef[1]) = f;
    }
  for (size_t k = 0; k < g.edges.size(); ++k) {
    const auto& ef = edgeFaces[k];
    if (g.edges[k].faces != 2 || ef[1] < 0) continue;
    int sa = 0, sb = 0;
    for (int s = 0; s < 3; ++s) {
      if (g.faceEdge[ef[0]][s] == int(k)) sa = g.faceSign[ef[0]][s];
      if (g.faceEdge[ef[1]][s] == int(k)) sb = g.faceSign[ef[1]][s];
    }
    const int lo = std::min(ef[0], ef[1]), hi = std::max(ef[0], ef[1]);
    t.emplace_back(lo, hi, double(sa * sb));
  }
  Eigen::SparseMatrix<double> L(g.nF, g.nF);
  L.setFromTriplets(t.begin(), t.end());
  sim::SymmetricSolver solver(sim::LinearSolverKind::Supernodal, sim::SparseOrdering::Amd);
  if (!solver.factorize(L)) throw std::logic_error("direction field: face Laplacian not positive definite");
  const Eigen::VectorXd x = solver.solve(Eigen::Map<const Eigen::VectorXd>(b.data(), g.nF));
  std::vector<double> phi(g.edges.size(), 0.0);
  for (int f = 0; f < g.nF; ++f)
    for (int s = 0; s < 3; ++s) phi[g.faceEdge[f][s]] += g.faceSign[f][s] * x[f];
  return phi;
}

// Target field q (as real pairs) for curvature / direction alignment.
Eigen::VectorXd alignmentTarget(const FieldGeometry& g, const TriangleMesh& mesh, const DirectionFieldOptions& opt) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2 * g.nV);
  const auto P = [&](int v) -> Eigen::Vector3d { return mesh.V.row(v).transpose(); };
  if (opt.align == DirectionFieldOptions::Align::Direction) {
    for (int v = 0; v < g.nV; ++v) {
      const Eigen::Vector3d t = opt.direction - opt.direction.dot(g.normal[v]) * g.normal[v];
      const double a = opt.N * g.angleAt(v, t);
      q[2 * v] = t.norm() * std::cos(a);
      q[2 * v + 1] = t.norm() * std::sin(a);
    }
  } else {
    // Curvature tensor per vertex (Cohen-Steiner & Morvan): sum over edges of the signed dihedral
    // angle times half the length times e e^T; its major axis is the minimum-curvature line.
    std::vector<Eigen::Matrix3d> T(g.nV, Eigen::Matrix3d::Zero());
    std::vector<std::array<int, 2>> edgeFaces(g.edges.size(), {-1, -1});
    for (int f = 0; f < g.nF; ++f)
      for (int s = 0; s < 3; ++s) {
        auto& ef = edgeFaces[g.faceEdge[f][s]];
        (ef[0] < 0 ? ef[0] : ef[1]) = f;
      }
    const auto faceNormal = [&](int f) -> Eigen::Vector3d {
      return (P(mesh.F(f, 1)) - P(mesh.F(f, 0))).cross(P(mesh.F(f, 2)) - P(mesh.F(f, 0))).normalized();
    };
    for (size_t k = 0; k < g.edges.size(); ++k) {
      const auto& e = g.edges[k];
      if (e.faces != 2 || edgeFaces[k][1] < 0) continue;
      const Eigen::Vector3d n0 = faceNormal(edgeFaces[k][0]), n1 = faceNormal(edgeFaces[k][1]);
      Eigen::Vector3d d = P(e.j) - P(e.i);
      const double len = d.norm();
      if (len <= 0 || !n0.allFinite() || !n1.allFinite()) continue;
      d /= len;
      double beta = std::atan2(n0.cross(n1).norm(), n0.dot(n1));
      // sign: convex if the opposite vertex of face 1 lies below face 0's plane
      int f1 = edgeFaces[k][1], o1 = -1;
      for (int c = 0; c < 3; ++c)
        if (mesh.F(f1, c) != e.i && mesh.F(f1, c) != e.j) o1 = mesh.F(f1, c);
      if (o1 >= 0 && (P(o1) - P(e.i)).dot(n0) > 0) beta = -beta;
      const Eigen::Matrix3d c = 0.5 * beta * len * d * d.transpose();
      T[e.i] += c;
      T[e.j] += c;
    }
    // |q| = |k1 - k2| relative to the mean of |k1| + |k2| over the surface: umbilic regions (a
    // sphere) pull weakly, and on a cylinder |q| = 1.
    double curvatureScale = 0;
    for (int v = 0; v < g.nV; ++v) {
      const double a = g.e1[v].dot(T[v] * g.e1[v]), b = g.e1[v].dot(T[v] * g.e2[v]),
                   c = g.e2[v].dot(T[v] * g.e2[v]);
      const double half = 0.5 * std::hypot(a - c, 2.0 * b), mean = 0.5 * (a + c);
      curvatureScale += (std::abs(mean + half) + std::abs(mean - half)) / g.area[v];
    }
    curvatureScale /= g.nV;
    for (int v = 0; v < g.nV; ++v) {
      const double a = g.e1[v].dot(T[v] * g.e1[v]), b = g.e1[v].dot(T[v] * g.e2[v]),
                   c = g.e2[v].dot(T[v] * g.e2[v]);
      const double mag = std::hypot(a - c, 2.0 * b) / g.area[v] / std::max(curvatureScale, 1e-300);
      const double ang = 0.5 * opt.N * std::atan2(2.0 * b, a - c);
      q[2 * v] = mag * std::cos(ang);
      q[2 * v + 1] = mag * std::sin(ang);
    }
  }
  if (opt.align == DirectionFieldOptions::Align::Direction) {  // mean magnitude 1
    double mean = 0;
    for (int v = 0; v < g.nV; ++v) mean += std::hypot(q[2 * v], q[2 * v + 1]);
    mean /= g.nV;
    if (mean > 0) q /= mean;
  }
  return q;
}

double massNorm(const FieldGeometry& g, const Eigen::VectorXd& x) {
  double s = 0;
  for (int v = 0; v < g.nV; ++v) s += g.area[v] * (x[2 * v] * x[2 * v] + x[2 * v + 1] * x[2 * v + 1]);
  return std::sqrt(s);
}

Eigen::VectorXd massTimes(const FieldGeometry& g, const Eigen::VectorXd& x) {
  Eigen::VectorXd y(x.size());
  for (int v = 0; v < g.nV; ++v) {
    y[2 * v] = g.area[v] * x[2 * v];
    y[2 * v + 1] = g.area[v] * x[2 * v + 1];
  }
  return y;
}

// The solves of one field: the energy matrix for the (possibly corrected) connection rho, factored
// at the shifts it is needed at; every factorisation shares one symbolic analysis.
struct FieldSolver {
  const FieldGeometry& g;
  int N;
  const std::vector<double>& rho;
  double regularization;
  sim::SymmetricSolver solver{sim::LinearSolverKind::Supernodal, sim::SparseOrdering::Amd};
  double factoredShift = -1;
  int solves = 0, factorizations = 0;

  FieldSolver(const FieldGeometry& geometry, int n, const std::vector<double>& r) : g(geometry), N(n), rho(r) {
    double diagSum = 0, areaSum = 0;
    for (const auto& e : g.edges) diagSum += 2 * e.w;
    for (double a : g.area) areaSum += a;
    regularization = 1e-9 * diagSum / areaSum;  // A is singular for flat connections
  }
  // x = (A + shift M)^-1 M y
  Eigen::VectorXd solve(double shift, const Eigen::VectorXd& y) {
    if (shift != factoredShift) {
      // AMD: on surface meshes it orders about as well as METIS at a fraction of the analysis time
      if (!solver.factorize(energyMatrix(g, N, rho, shift + regularization)))
        throw std::logic_error("direction field: energy matrix not positive definite");
      factoredShift = shift;
      ++factorizations;
    }
    ++solves;
    return solver.solve(massTimes(g, y));
  }
  // Energy of the unit field y (normalised per vertex), plus the alignment term
  // shift * sum_v area_v |y_v - q_v|^2 for unit y when q is given.
  double unitEnergy(const Eigen::VectorXd& y, double shift = 0, const Eigen::VectorXd* q = nullptr) const {
    std::vector<double> ang(g.nV);
    for (int v = 0; v < g.nV; ++v) ang[v] = std::atan2(y[2 * v + 1], y[2 * v]);
    double E = 0;
    for (size_t k = 0; k < g.edges.size(); ++k) {
      const auto& e = g.edges[k];
      E += e.w * 2.0 * (1.0 - std::cos(ang[e.j] - ang[e.i] - N * rho[k]));
    }
    if (q)
      for (int v = 0; v < g.nV; ++v) {
        const double qx = (*q)[2 * v], qy = (*q)[2 * v + 1];
        E += shift * g.area[v] * (1.0 + qx * qx + qy * qy - 2.0 * (qx * std::cos(ang[v]) + qy * std::sin(ang[v])));
      }
    return E;
  }
};

Eigen::VectorXd normalisedPerVertex(Eigen::VectorXd y) {
  for (Eigen::Index v = 0; v < y.size() / 2; ++v) {
    const double n = std::hypot(y[2 * v], y[2 * v + 1]);
    if (n > 0) y.segment<2>(2 * v) /= n;
  }
  return y;
}

// Smallest eigenvector of (A, M) by inverse power iteration from a fixed pseudo-random start;
// stops when the Rayleigh quotient 1 / |y|_M settles (relative 1e-8) or after `iterations`.
Eigen::VectorXd smoothestField(FieldSolver& fs, int iterations) {
  std::mt19937 rng(12345);
  std::normal_distribution<double> nd;
  Eigen::VectorXd x(2 * fs.g.nV);
  for (Eigen::Index k = 0; k < x.size(); ++k) x[k] = nd(rng);
  double previous = 0;
  for (int it = 0; it < std::max(1, iterations); ++it) {
    x = fs.solve(0.0, x);
    const double norm = massNorm(fs.g, x);
    x /= norm;
    if (it > 0 && std::abs(norm - previous) <= 1e-8 * norm) break;
    previous = norm;
  }
  return x;
}

// Unit refinement: the linear solves let |u| vary, and on surfaces of mixed curvature (a torus)
// they buy smoothness with pairs of singularities that a unit field does not need. A proximal
// descent on the unit field's energy: solve (A + (s + s_a) M) x = M (s x^ + s_a q), x^ the
// normalised current field, while the unit energy falls. Returns the unit field.
Eigen::VectorXd refineUnit(FieldSolver& fs, Eigen::VectorXd x, double s, int iterations, double sa,
                           const Eigen::VectorXd* q, double* energy) {
  Eigen::VectorXd xh = normalisedPerVertex(std::move(x));
  double E = fs.unitEnergy(xh, sa, q);
  for (int it = 0; it < iterations; ++it) {
    Eigen::VectorXd rhs = s * xh;
    if (q) rhs += sa * *q;
    Eigen::VectorXd xn = normalisedPerVertex(fs.solve(s + sa, rhs));
    const double En = fs.unitEnergy(xn, sa, q);
    if (!(En < E)) break;
    const bool settled = E - En <= 1e-6 * E;
    xh = std::move(xn);
    E = En;
    if (settled) break;
  }
  if (energy) *energy = E;
  return xh;
}


// The coarse field at the fine vertices: per fine vertex the closest point on the coarse mesh; the
// three coarse directions there, projected into the fine tangent plane, averaged as N-th powers
// with the barycentric weights.
Eigen::VectorXd transferField(const FieldGeometry& g, const TriangleMesh& mesh, const TriangleMesh& coarse,
                              const DirectionField& cf) {
  const SurfaceQuery query(coarse);
  std::vector<Eigen::Vector3d> pts(g.nV);
  for (int v = 0; v < g.nV; ++v) pts[v] = mesh.V.row(v).transpose();
  const std::vector<ClosestPoint> cps = query.closest(pts, 1);
  Eigen::VectorXd x(2 * g.nV);
  for (int v = 0; v < g.nV; ++v) {
    const ClosestPoint& cp = cps[v];
    double zx = 0, zy = 0;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d d = cf.dir[coarse.F(cp.face, c)];
      const Eigen::Vector3d t = d - d.dot(g.normal[v]) * g.normal[v];
      const double a = cf.N * g.angleAt(v, t), w = cp.barycentric[c] * t.norm() + 1e-12 * c;
      zx += w * std::cos(a);
      zy += w * std::sin(a);
    }
    const double n = std::max(std::hypot(zx, zy), 1e-300);
    x[2 * v] = zx / n;
    x[2 * v + 1] = zy / n;
  }
  return x;
}

// Gauss-Seidel sweeps on the unit field: each vertex takes the direction of the weighted sum of
// its neighbours transported to it (plus the alignment pull sa area q), i.e. the exact minimiser
// of the unit energy in that vertex alone. Boundary vertices stay fixed with `fixBoundary`.
void smoothUnitField(const FieldGeometry& g, int N, const std::vector<double>& rho, Eigen::VectorXd& x, int sweeps,
                     double sa, const Eigen::VectorXd* q, bool fixBoundary) {
  if (fixBoundary)
    for (int v = 0; v < g.nV; ++v)
      if (g.boundaryVertex[v] && g.boundaryTangent[v].norm() > 0) {
        const double a = N * g.angleAt(v, g.boundaryTangent[v]);
        x[2 * v] = std::cos(a);
        x[2 * v + 1] = std::sin(a);
      }
  // adjacency with the transport into each vertex
  std::vector<int> start(g.nV + 1, 0);
  for (const auto& e : g.edges) ++start[e.i + 1], ++start[e.j + 1];
  for (int v = 0; v < g.nV; ++v) start[v + 1] += start[v];
  std::vector<int> fill(start.begin(), start.end() - 1), other(start.back());
  std::vector<double> wc(start.back()), ws(start.back());
  for (size_t k = 0; k < g.edges.size(); ++k) {
    const auto& e = g.edges[k];
    // u_j ~ e^{i N rho} u_i: into j from i rotates by +N rho, into i from j by -N rho
    const double c = std::cos(N * rho[k]), s = std::sin(N * rho[k]);
    int p = fill[e.j]++;
    other[p] = e.i, wc[p] = e.w * c, ws[p] = e.w * s;
    p = fill[e.i]++;
    other[p] = e.j, wc[p] = e.w * c, ws[p] = -e.w * s;
  }
  for (int it = 0; it < sweeps; ++it)
    for (int v = 0; v < g.nV; ++v) {
      if (fixBoundary && g.boundaryVertex[v] && g.boundaryTangent[v].norm() > 0) continue;
      double zx = 0, zy = 0;
      for (int p = start[v]; p < start[v + 1]; ++p) {
        const double ux = x[2 * other[p]], uy = x[2 * other[p] + 1];
        zx += wc[p] * ux - ws[p] * uy;
        zy += ws[p] * ux + wc[p] * uy;
      }
      if (q) {
        zx += sa * g.area[v] * (*q)[2 * v];
        zy += sa * g.area[v] * (*q)[2 * v + 1];
      }
      const double n = std::hypot(zx, zy);
      if (n > 1e-300) x[2 * v] = zx / n, x[2 * v + 1] = zy / n;
    }
}

}  // namespace

DirectionField computeDirectionField(const TriangleMesh& mesh, const DirectionFieldOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (opt.N < 1) throw std::logic_error("direction field: N must be >= 1");
  for (const auto& p : opt.placed) {
    const int k = opt.N - p.valence;
    if (k == 0 || std::abs(k) > 2)
      throw InputError("direction field: placed singularity valence " + std::to_string(p.valence) +
                       " is not one of N-2, N-1, N+1, N+2 for N = " + std::to_string(opt.N));
  }
  const FieldGeometry g = buildGeometry(mesh);
  const int N = opt.N;
  Eigen::VectorXd x;
  using Align = DirectionFieldOptions::Align;
  bool hasBoundary = false;
  for (bool b : g.boundaryVertex) hasBoundary = hasBoundary || b;
  const bool aligned = (opt.align == Align::Curvature || opt.align == Align::Direction) && opt.alignWeight > 0;
  std::vector<double> rho = edgeRho(g);
  int solves = 0, factorizations = 0;
  if (opt.coarseVertices > 0 && g.nV > 2 * opt.coarseVertices) {
    // Large meshes: the field of a decimated copy, carried over and smoothed here (the sparse
    // factor of a 200k-vertex mesh costs seconds; the field's features are much coarser).
    const TriangleMesh coarse = detail::decimateMesh(mesh, opt.coarseVertices);
    if (coarse.V.rows() < g.nV) {
      DirectionFieldOptions copt = opt;
      copt.coarseVertices = 0;
      const DirectionField cf = computeDirectionField(coarse, copt);
      solves = cf.linearSolves;
      factorizations = cf.factorizations;
      x = transferField(g, mesh, coarse, cf);
      Eigen::VectorXd q;
      if (aligned) q = alignmentTarget(g, mesh, opt);
      smoothUnitField(g, N, rho, x, opt.fineSweeps, aligned ? opt.alignWeight * 100.0 / (g.diagonal * g.diagonal) : 0.0,
                      aligned ? &q : nullptr, opt.align == Align::Boundary && hasBoundary);
    }
  }
  if (x.size() == 0) {
    if (!opt.placed.empty()) {
      const std::vector<double> phi = placedCorrection(g, mesh, N, opt.placed);
      for (size_t k = 0; k < rho.size(); ++k) rho[k] += phi[k];
    }
    FieldSolver fs(g, N, rho);
    struct CountOnExit {
      const FieldSolver& f;
      int &s, &c;
      ~CountOnExit() { s = f.solves, c = f.factorizations; }
    } countOnExit{fs, solves, factorizations};
    double h = 0;
    for (const auto& e : g.edges) h += (mesh.V.row(e.j) - mesh.V.row(e.i)).norm();
    h /= std::max<size_t>(1, g.edges.size());
    const double sRefine = opt.unitStiffness / (h * h);
    // alignment shift: the target is smoothed over ~ 0.1 diagonal / sqrt(weight)
    const double perWeight = 100.0 / (g.diagonal * g.diagonal);

    if (opt.align == Align::Boundary && hasBoundary) {
      // Dirichlet: boundary values fixed to a family along the boundary, interior minimises E.
      Eigen::VectorXd xb = Eigen::VectorXd::Zero(2 * g.nV);
      std::vector<int> interior(g.nV, -1);
      int nI = 0;
      for (int v = 0; v < g.nV; ++v) {
        if (g.boundaryVertex[v] && g.boundaryTangent[v].norm() > 0) {
          const double a = N * g.angleAt(v, g.boundaryTangent[v]);
          xb[2 * v] = std::cos(a);
          xb[2 * v + 1] = std::sin(a);
        } else {
          interior[v] = nI++;
        }
      }
      x = xb;
      if (nI > 0) {
        const Eigen::SparseMatrix<double> H = energyMatrix(g, N, rho, fs.regularization);
        const Eigen::SparseMatrix<double> Hs = H.selfadjointView<Eigen::Upper>();
        std::vector<Eigen::Triplet<double>> t;
        Eigen::VectorXd rhs = Eigen::VectorXd::Zero(2 * nI);
        for (int col = 0; col < Hs.outerSize(); ++col)
          for (Eigen::SparseMatrix<double>::InnerIterator it(Hs, col); it; ++it) {
            const int r = int(it.row()), vr = r / 2, vc = col / 2;
            if (interior[vr] < 0) continue;
            const int rr = 2 * interior[vr] + r % 2;
            if (interior[vc] >= 0) {
              const int cc = 2 * interior[vc] + col % 2;
              if (rr <= cc) t.emplace_back(rr, cc, it.value());
            } else {
              rhs[rr] -= it.value() * xb[col];
            }
          }
        Eigen::SparseMatrix<double> HI(2 * nI, 2 * nI);
        HI.setFromTriplets(t.begin(), t.end());
        sim::SymmetricSolver solver(sim::LinearSolverKind::Supernodal, sim::SparseOrdering::Amd);
        if (!solver.factorize(HI)) throw std::logic_error("direction field: interior system not positive definite");
        const Eigen::VectorXd xi = solver.solve(rhs);
        for (int v = 0; v < g.nV; ++v)
          if (interior[v] >= 0) x.segment<2>(2 * v) = xi.segment<2>(2 * interior[v]);
      }
    } else if (aligned) {
      // Two starts again, the aligned solve and the smoothest field, each refined with the
      // alignment term; the lower total energy wins (where the target is noise, e.g. the
      // curvature lines of a sphere, the aligned solve is full of singularities).
      const double sa = opt.alignWeight * perWeight;
      const Eigen::VectorXd q = alignmentTarget(g, mesh, opt);
      x = fs.solve(sa, q);
      if (opt.unitIterations > 0) {
        Eigen::VectorXd y = smoothestField(fs, opt.powerIterations);
        double E0 = 0, E1 = 0;
        x = refineUnit(fs, x, sRefine, opt.unitIterations, sa, &q, &E0);
        y = refineUnit(fs, y, sRefine, opt.unitIterations, sa, &q, &E1);
        if (E1 < E0) x = y;
      }
    } else {
      // Two starts, the smoothest (relaxed) field and the field aligned to the curvature lines,
      // each refined as a unit field; the smoother one wins. The first is right on a sphere, the
      // second on a torus of revolution, where the relaxed optimum has pairs of singularities
      // that the unit optimum does not.
      // (placed singularities: the corrected connection decides, the curvature start does not)
      x = smoothestField(fs, opt.powerIterations);
      Eigen::VectorXd y;
      if (opt.unitIterations > 0 && opt.placed.empty()) {
        DirectionFieldOptions curv = opt;
        curv.align = Align::Curvature;
        y = fs.solve(perWeight, alignmentTarget(g, mesh, curv));
      }
      if (opt.unitIterations > 0) {
        double E0 = 0, E1 = 0;
        x = refineUnit(fs, x, sRefine, opt.unitIterations, 0.0, nullptr, &E0);
        if (y.size() > 0) {
          y = refineUnit(fs, y, sRefine, opt.unitIterations, 0.0, nullptr, &E1);
          if (E1 < E0) x = y;
        }
      }
    }
  }

  DirectionField out;
  out.N = N;
  out.normal = g.normal;
  out.dir.resize(g.nV);
  std::vector<double> psi(g.nV);
  for (int v = 0; v < g.nV; ++v) {
    psi[v] = std::atan2(x[2 * v + 1], x[2 * v]);
    const double a = psi[v] / N;
    out.dir[v] = std::cos(a) * g.e1[v] + std::sin(a) * g.e2[v];
  }
  out.smoothnessEnergy = energyOf(g, N, psi);
  out.linearSolves = solves;
  out.factorizations = factorizations;
  out.singularities = singularitiesOf(g, mesh, N, psi);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

double directionFieldEnergy(const TriangleMesh& mesh, int N, const std::vector<Eigen::Vector3d>& dir,
                            std::vector<FieldSingularity>* singularities) {
  const FieldGeometry g = buildGeometry(mesh);
  if (int(dir.size()) != g.nV) throw std::logic_error("directionFieldEnergy: one direction per vertex expected");
  std::vector<double> psi(g.nV);
  for (int v = 0; v < g.nV; ++v) psi[v] = N * g.angleAt(v, dir[v]);
  if (singularities) *singularities = singularitiesOf(g, mesh, N, psi);
  return energyOf(g, N, psi);
}

std::vector<PlacedSingularity> parsePlacedSingularities(const std::string& text, const std::string& name, int N) {
  std::vector<PlacedSingularity> out;
  std::istringstream in(text);
  std::string line;
  long lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string tok;
    std::vector<std::string> toks;
    while (ls >> tok) toks.push_back(tok);
    if (toks.empty()) continue;
    if (toks.size() != 4)
      throw InputError(name, lineNo, "expected \"x y z valence\", got " + std::to_string(toks.size()) + " fields");
    PlacedSingularity p;
    p.line = lineNo;
    for (int c = 0; c < 3; ++c) {
      char* end = nullptr;
      const double v = std::strtod(toks[c].c_str(), &end);
      if (end == toks[c].c_str() || *end != '\0') throw InputError(name, lineNo, "not a number: \"" + toks[c] + "\"");
      if (!std::isfinite(v)) throw InputError(name, lineNo, "coordinate is not finite");
      p.position[c] = v;
    }
    char* end = nullptr;
    const long val = std::strtol(toks[3].c_str(), &end, 10);
    if (end == toks[3].c_str() || *end != '\0')
      throw InputError(name, lineNo, "valence is not an integer: \"" + toks[3] + "\"");
    const long k = N - val;
    if (k == 0 || k > 2 || k < -2)
      throw InputError(name, lineNo, "valence " + toks[3] + " is not a singular valence for N = " + std::to_string(N) +
                                         " (use " + std::to_string(N - 2) + ".." + std::to_string(N + 2) + ", not " +
                                         std::to_string(N) + ")");
    p.valence = int(val);
    out.push_back(p);
  }
  return out;
}

std::vector<PlacedSingularity> readPlacedSingularities(const std::string& path, int N) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, 0, "cannot open the singularities file");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw InputError(path, 0, "cannot read the singularities file");
  return parsePlacedSingularities(ss.str(), path, N);
}

DirectionFieldOptions::Align parseFieldAlign(const std::string& text, const std::string& flag) {
  using Align = DirectionFieldOptions::Align;
  if (text == "none") return Align::None;
  if (text == "curvature") return Align::Curvature;
  if (text == "boundary") return Align::Boundary;
  if (text == "direction") return Align::Direction;
  throw InputError(flag + ": expected none, curvature, boundary or direction, got \"" + text + "\"");
}

const char* fieldAlignName(DirectionFieldOptions::Align align) {
  switch (align) {
    case DirectionFieldOptions::Align::None: return "none";
    case DirectionFieldOptions::Align::Curvature: return "curvature";
    case DirectionFieldOptions::Align::Boundary: return "boundary";
    case DirectionFieldOptions::Align::Direction: return "direction";
  }
  return "none";
}

}  // namespace weft
