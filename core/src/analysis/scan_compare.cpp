// Scan registration and deviation (see weft/analysis/scan_compare.hpp).
#include "weft/analysis/scan_compare.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include "weft/analysis/design_model.hpp"
#include "weft/errors.hpp"
#include "weft/surface_query.hpp"

namespace weft::analysis {
namespace {

struct Reference {
  TriangleMesh mesh;
  std::vector<int> faceRibbon;
  std::unique_ptr<SurfaceQuery> query;
};

Reference buildReference(const Design& d) {
  Reference r;
  r.mesh = ribbonSurfaceMesh(d);
  // ribbonSurfaceMesh: 2 triangles per edge, ribbons in order (those with geometry)
  for (size_t k = 0; k < d.ribbons.size(); ++k) {
    const auto& rb = d.ribbons[k];
    if (rb.points.size() < 2 || rb.normals.empty()) continue;
    for (size_t e = 0; e < rb.normals.size(); ++e) r.faceRibbon.insert(r.faceRibbon.end(), 2, (int)k);
  }
  r.query = std::make_unique<SurfaceQuery>(r.mesh);
  return r;
}

Eigen::Vector3d faceNormal(const TriangleMesh& m, int f) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  Eigen::Vector3d n = (b - a).cross(c - a);
  const double l = n.norm();
  return l > 0 ? Eigen::Vector3d(n / l) : Eigen::Vector3d::UnitZ();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, (size_t)std::floor(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Point-to-plane ICP from (R, t); returns the trimmed mean squared distance at the end.
double icp(const Reference& ref, const std::vector<Eigen::Vector3d>& pts, Eigen::Matrix3d& R, Eigen::Vector3d& t,
           int iterations, double trim, double stepTol, int threads, int* done = nullptr) {
  const int n = (int)pts.size();
  std::vector<Eigen::Vector3d> moved(n);
  double msd = 0;
  int it = 0;
  for (; it <= iterations; ++it) {
    for (int i = 0; i < n; ++i) moved[i] = R * pts[i] + t;
    const std::vector<ClosestPoint> cp = ref.query->closest(moved, threads);
    std::vector<double> dist(n);
    for (int i = 0; i < n; ++i) dist[i] = std::sqrt(cp[i].squaredDistance);
    const double cut = trim * quantile(dist, 0.5) + 1e-300;
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    double sum = 0;
    int kept = 0;
    for (int i = 0; i < n; ++i) {
      if (dist[i] > cut) continue;
      Eigen::Vector3d nrm;
      if (cp[i].featureDim == 2) nrm = faceNormal(ref.mesh, cp[i].face);
      else if (dist[i] > 0) nrm = (moved[i] - cp[i].point) / dist[i];
      else continue;
      const double r = nrm.dot(moved[i] - cp[i].point);
      Eigen::Matrix<double, 6, 1> J;
      J << moved[i].cross(nrm), nrm;
      A += J * J.transpose();
      b -= J * r;
      sum += dist[i] * dist[i];
      ++kept;
    }
    msd = kept ? sum / kept : 0;
    if (done) *done = it;
    if (it == iterations || kept < 6) break;
    A.diagonal().array() += 1e-12 * (A.trace() + 1e-300);
    const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
    const Eigen::Vector3d w = x.head<3>();
    const Eigen::Matrix3d dR = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w / w.norm()).toRotationMatrix()
                                            : Eigen::Matrix3d::Identity();
    R = dR * R;
    t = dR * t + x.tail<3>();
    double maxMove = 0;
    for (int i = 0; i < n; i += std::max(1, n / 64)) maxMove = std::max(maxMove, ((dR - Eigen::Matrix3d::Identity()) * moved[i] + x.tail<3>()).norm());
    if (maxMove < stepTol) break;
  }
  return msd;
}

std::vector<Eigen::Matrix3d> cubeRotations() {
  std::vector<Eigen::Matrix3d> out;
  const int perm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (auto& p : perm)
    for (int s = 0; s < 8; ++s) {
      Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) M(r, p[r]) = (s >> r) & 1 ? -1 : 1;
      if (M.determinant() > 0) out.push_back(M);
    }
  return out;  // 24
}

Eigen::Matrix3d principalAxes(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& c) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) C += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Eigen::Matrix3d V = es.eigenvectors();
  if (V.determinant() < 0) V.col(0) = -V.col(0);
  return V;
}

}  // namespace

ScanCompareResult compareScan(const Design& d, const std::vector<Eigen::Vector3d>& scan, const ScanCompareOptions& o) {
  if (scan.size() < 10) throw InputError("scan: fewer than 10 points");
  ScanCompareResult res;
  res.diagonal = d.bboxDiagonal > 0 ? d.bboxDiagonal : 1;
  Reference ref = buildReference(d);
  // reference samples for the initial alignment: the mesh vertices
  std::vector<Eigen::Vector3d> refPts;
  for (Eigen::Index i = 0; i < ref.mesh.V.rows(); ++i) refPts.push_back(ref.mesh.V.row(i).transpose());
  Eigen::Vector3d cRef = Eigen::Vector3d::Zero(), cScan = Eigen::Vector3d::Zero();
  for (const auto& p : refPts) cRef += p;
  cRef /= (double)refPts.size();
  for (const auto& p : scan) cScan += p;
  cScan /= (double)scan.size();
  const Eigen::Matrix3d Vref = principalAxes(refPts, cRef), Vscan = principalAxes(scan, cScan);

  auto subsample = [&](int count) {
    std::vector<Eigen::Vector3d> s;
    const size_t step = std::max<size_t>(1, scan.size() / std::max(1, count));
    for (size_t i = 0; i < scan.size(); i += step) s.push_back(scan[i]);
    return s;
  };
  const std::vector<Eigen::Vector3d> few = subsample(o.startSamples);
  std::vector<Eigen::Matrix3d> starts;
  for (int s = 0; s < 4; ++s) {
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    if (s & 1) S(0, 0) = S(2, 2) = -1;
    if (s & 2) S(1, 1) = S(2, 2) = -1;
    starts.push_back(Vref * S * Vscan.transpose());
  }
  for (const auto& Q : cubeRotations()) starts.push_back(Q);
  double best = 1e300;
  const double tol = o.tolerance * res.diagonal;
  for (size_t k = 0; k < starts.size(); ++k) {
    Eigen::Matrix3d R = starts[k];
    Eigen::Vector3d t = cRef - R * cScan;
    const double msd = icp(ref, few, R, t, o.startIterations, o.trim, tol, 1);
    if (msd < best) {
      best = msd;
      res.bestStart = (int)k;
      res.rotation = R;
      res.translation = t;
    }
  }
  const std::vector<Eigen::Vector3d> fit = subsample(o.maxPoints);
  const double msd = icp(ref, fit, res.rotation, res.translation, o.maxIterations, o.trim, tol, 0, &res.iterations);
  res.rms = std::sqrt(msd);

  std::vector<Eigen::Vector3d> moved(scan.size());
  for (size_t i = 0; i < scan.size(); ++i) moved[i] = res.rotation * scan[i] + res.translation;
  const std::vector<ClosestPoint> cp = ref.query->closest(moved, 0);
  res.distances.resize(scan.size());
  res.ribbonOfPoint.resize(scan.size());
  std::vector<std::vector<double>> per(d.ribbons.size());
  double sum = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    res.distances[i] = std::sqrt(cp[i].squaredDistance);
    res.ribbonOfPoint[i] = cp[i].face >= 0 ? ref.faceRibbon[cp[i].face] : -1;
    if (res.ribbonOfPoint[i] >= 0) per[res.ribbonOfPoint[i]].push_back(res.distances[i]);
    sum += res.distances[i];
    res.max = std::max(res.max, res.distances[i]);
  }
  res.mean = sum / (double)scan.size();
  res.p95 = quantile(res.distances, 0.95);
  for (size_t k = 0; k < d.ribbons.size(); ++k) {
    RibbonDeviation rd;
    rd.ribbon = (int)k;
    rd.label = d.ribbons[k].label;
    rd.points = (int)per[k].size();
    if (!per[k].empty()) {
      double s = 0;
      for (double v : per[k]) s += v, rd.max = std::max(rd.max, v);
      rd.mean = s / (double)per[k].size();
      rd.p95 = quantile(per[k], 0.95);
    }
    res.ribbons.push_back(rd);
  }
  return res;
}

// ---------------------------------------------------------------------------------------------
namespace {

std::vector<Eigen::Vector3d> readObjPoints(const std::string& path, std::istream& in) {
  std::vector<Eigen::Vector3d> out;
  std::string line;
  long ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    if (line.size() > 1 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) {
      std::istringstream ss(line.substr(2));
      Eigen::Vector3d p;
      if (!(ss >> p.x() >> p.y() >> p.z()) || !p.allFinite()) throw InputError(path, ln, "bad vertex line");
      out.push_back(p);
    }
  }
  return out;
}

int plyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double plyValue(const unsigned char* b, const std::string& t, bool swap) {
  unsigned char tmp[8];
  const int n = plyTypeSize(t);
  std::memcpy(tmp, b, n);
  if (swap) std::reverse(tmp, tmp + n);
  if (t == "float" || t == "float32") { float v; std::memcpy(&v, tmp, 4); return v; }
  if (t == "double" || t == "float64") { double v; std::memcpy(&v, tmp, 8); return v; }
  if (t == "char" || t == "int8") return (double)(int8_t)tmp[0];
  if (t == "uchar" || t == "uint8") return (double)tmp[0];
  if (t == "short" || t == "int16") { int16_t v; std::memcpy(&v, tmp, 2); return v; }
  if (t == "ushort" || t == "uint16") { uint16_t v; std::memcpy(&v, tmp, 2); return v; }
  if (t == "int" || t == "int32") { int32_t v; std::memcpy(&v, tmp, 4); return v; }
  uint32_t v;
  std::memcpy(&v, tmp, 4);
  return v;
}

std::vector<Eigen::Vector3d> readPlyPoints(const std::string& path, std::istream& in) {
  std::string line, format;
  long ln = 0;
  std::getline(in, line);
  ++ln;
  if (line.rfind("ply", 0) != 0) throw InputError(path, 1, "not a PLY file (no 'ply' magic)");
  struct Prop { std::string type, name; };
  std::vector<Prop> props;
  long count = -1;
  bool inVertex = false, vertexSeen = false;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string kw;
    ss >> kw;
    if (kw == "format") ss >> format;
    else if (kw == "element") {
      std::string name;
      long n = -1;
      ss >> name >> n;
      if (vertexSeen && inVertex) inVertex = false;
      if (name == "vertex") {
        if (n < 0) throw InputError(path, ln, "bad vertex count");
        count = n;
        inVertex = vertexSeen = true;
      } else if (!vertexSeen) throw InputError(path, ln, "the vertex element must come first");
      else inVertex = false;
    } else if (kw == "property" && inVertex) {
      std::string type, name;
      ss >> type;
      if (type == "list") throw InputError(path, ln, "list property in the vertex element");
      ss >> name;
      if (!plyTypeSize(type)) throw InputError(path, ln, "unknown property type '" + type + "'");
      props.push_back({type, name});
    } else if (kw == "end_header") break;
  }
  if (count < 0) throw InputError(path, ln, "no vertex element");
  int ix = -1, iy = -1, iz = -1;
  for (size_t k = 0; k < props.size(); ++k) {
    if (props[k].name == "x") ix = (int)k;
    if (props[k].name == "y") iy = (int)k;
    if (props[k].name == "z") iz = (int)k;
  }
  if (ix < 0 || iy < 0 || iz < 0) throw InputError(path, ln, "the vertex element has no x, y, z");
  std::vector<Eigen::Vector3d> out;
  out.reserve((size_t)std::min<long>(count, 50000000));
  if (format == "ascii") {
    for (long i = 0; i < count; ++i) {
      if (!std::getline(in, line)) throw InputError(path, ln, "truncated: " + std::to_string(i) + " of " + std::to_string(count) + " vertices");
      ++ln;
      std::istringstream ss(line);
      std::vector<double> v(props.size());
      for (auto& x : v)
        if (!(ss >> x)) throw InputError(path, ln, "bad vertex line");
      Eigen::Vector3d p(v[ix], v[iy], v[iz]);
      if (!p.allFinite()) throw InputError(path, ln, "non-finite vertex");
      out.push_back(p);
    }
    return out;
  }
  const bool little = format == "binary_little_endian";
  if (!little && format != "binary_big_endian") throw InputError(path, 0, "unknown PLY format '" + format + "'");
  uint16_t probe = 1;
  const bool hostLittle = *reinterpret_cast<unsigned char*>(&probe) == 1;
  const bool swap = little != hostLittle;
  std::vector<int> offset(props.size());
  int stride = 0;
  for (size_t k = 0; k < props.size(); ++k) offset[k] = stride, stride += plyTypeSize(props[k].type);
  std::vector<unsigned char> rec(stride);
  for (long i = 0; i < count; ++i) {
    if (!in.read(reinterpret_cast<char*>(rec.data()), stride))
      throw InputError(path, 0, "truncated: " + std::to_string(i) + " of " + std::to_string(count) + " vertices");
    Eigen::Vector3d p(plyValue(&rec[offset[ix]], props[ix].type, swap), plyValue(&rec[offset[iy]], props[iy].type, swap),
                      plyValue(&rec[offset[iz]], props[iz].type, swap));
    if (!p.allFinite()) throw InputError(path, 0, "non-finite vertex " + std::to_string(i));
    out.push_back(p);
  }
  return out;
}

}  // namespace

std::vector<Eigen::Vector3d> readScanPoints(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the scan");
  char magic[4] = {0, 0, 0, 0};
  in.read(magic, 3);
  in.clear();
  in.seekg(0);
  std::vector<Eigen::Vector3d> pts =
      std::strncmp(magic, "ply", 3) == 0 ? readPlyPoints(path, in) : readObjPoints(path, in);
  if (pts.size() < 10) throw InputError(path, 0, "the scan has fewer than 10 points");
  return pts;
}

}  // namespace weft::analysis
