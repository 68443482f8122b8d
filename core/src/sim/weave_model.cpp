// WeaveModel implementation: state, joint maps, energies and the per-stencil generic assembler.
// Derivations: docs/sim.md. Conventions: weave_model.hpp.
#include "weft/sim/weave_model.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include "sim/dual2.hpp"
#include "weft/surface_query.hpp"

namespace weft::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr int kSeries = 30;

// C(s) = cos(sqrt s), S(s) = sin(sqrt s)/sqrt s, H(s) = (1 - cos sqrt s)/s and their first two
// derivatives in s, by their Taylor series (exact to rounding for s <= 50, i.e. |omega| <= 7).
void rotationSeries(double s, double f[3][3]) {
  for (int i = 0; i < 3; ++i) f[i][0] = f[i][1] = f[i][2] = 0;
  // coefficient of s^k: (-1)^k / (2k + o)!, o = 0, 1, 2; stop once the terms are below rounding
  for (int o = 0; o < 3; ++o) {
    double fact = 1;
    for (int m = 2; m <= o; ++m) fact *= m;  // o!
    double sk = 1;                            // s^k
    double skm1 = 0, skm2 = 0;                // s^(k-1), s^(k-2)
    for (int k = 0; k < kSeries; ++k) {
      const double a = ((k % 2) ? -1.0 : 1.0) / fact;
      f[o][0] += a * sk;
      if (k >= 1) f[o][1] += k * a * skm1;
      if (k >= 2) f[o][2] += k * (k - 1) * a * skm2;
      if (k >= 3 && std::abs(a) * (k * k + 1.0) * (1.0 + std::abs(s)) * std::abs(skm2) < 1e-18) break;
      skm2 = skm1;
      skm1 = sk;
      sk *= s;
      fact *= double(2 * k + o + 1) * double(2 * k + o + 2);
    }
  }
}

inline void seriesValues(double s, double out[3]) {
  double f[3][3];
  rotationSeries(s, f);
  for (int i = 0; i < 3; ++i) out[i] = f[i][0];
}
template <int N>
inline void seriesValues(const Dual2<N>& s, Dual2<N> out[3]) {
  double f[3][3];
  rotationSeries(s.v, f);
  for (int i = 0; i < 3; ++i) out[i] = chain1(s, f[i][0], f[i][1], f[i][2]);
}

// Rodrigues rotation R(w) v = C v + S (w x v) + H (w.v) w.
template <class T, class U>
auto rotate(const V3<T>& w, const V3<U>& v) {
  T s = dot(w, w);
  T f[3];
  seriesValues(s, f);
  return scale(v, f[0]) + scale(cross(w, v), f[1]) + scale(w, f[2] * dot(w, v));
}

struct JointEndConst {
  Eigen::Vector3d bs, ns;
  int label;
  double offset, normalSign;
  Eigen::Vector3d srcT, srcR;
  double srcTheta;
};

// The part of the joint map that is nonlinear in the joint variables: the edge tangent t_X, the
// normal offset c n and theta (x_a = pos + off - len t / 2, x_b = pos + off + len t / 2).
template <class T>
void jointMapFrame(const JointEndConst& c, const V3<T>& w, const T& alpha, V3<T>& t, V3<T>& off, T& theta) {
  using std::atan2;
  using std::cos;
  using std::sin;
  const T beta = alpha * (c.label == kLabelA ? -0.5 : 0.5);
  const V3<double> b(c.bs), n0(c.ns), nb(Eigen::Vector3d(c.ns.cross(c.bs)));
  const auto v = scale(b, cos(beta)) + scale(nb, sin(beta));
  t = rotate(w, v);
  const auto n = rotate(w, n0);
  off = scale(n, c.offset);
  const auto r1 = parallelTransport(V3<double>(c.srcT), t, V3<double>(c.srcR));
  const auto r2 = cross(t, r1);
  const auto d2 = scale(n, c.normalSign);
  theta = atan2(-dot(d2, r1), dot(d2, r2));
  const double k = std::round((c.srcTheta - value(theta)) / (2 * kPi));
  theta = theta + 2 * kPi * k;
}

// Joint map without the (linear) position: xa - pos, xb - pos, theta.
template <class T>
void jointMapT(const JointEndConst& c, const V3<T>& w, const T& alpha, const T& len, V3<T>& xa,
               V3<T>& xb, T& theta) {
  V3<T> t, off;
  jointMapFrame(c, w, alpha, t, off, theta);
  const auto e = scale(t, len);
  xa = off - scale(e, 0.5);
  xb = off + scale(e, 0.5);
}

// One arena per thread count for the whole process: constructing an arena per call costs more
// than a small assembly (measured: 3x the wall time of sphere_1 at resolution 5).
tbb::task_arena& arenaFor(int threads) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  std::lock_guard<std::mutex> lock(mutex);
  auto& a = arenas[threads];
  if (!a) a = std::make_unique<tbb::task_arena>(threads);
  return *a;
}

template <class F>
void runParallel(int threads, F&& f) {
  if (threads > 0) {
    arenaFor(threads).execute(f);
  } else {
    f();
  }
}

// f(segment) for every segment, in parallel on `threads` threads (f must touch only its segment).
template <class Seg, class F>
void forEachSegmentOn(int threads, std::vector<Seg>& segs, F&& f) {
  const int S = int(segs.size());
  runParallel(threads, [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, S, 8), [&](const tbb::blocked_range<int>& r) {
      for (int s = r.begin(); s < r.end(); ++s) f(segs[size_t(s)]);
    });
  });
}

Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& t) {
  Eigen::Vector3d a = std::abs(t[0]) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (a - a.dot(t) * t).normalized();
}
}  // namespace

// ----------------------------------------------------------------------------------------------
// Assembly data: per stencil the global variables it touches and the sparse slots of their pairs.
struct WeaveModel::Stencil {
  int seg = 0, kind = 0, idx = 0;  // kind 0: edge stencil j = idx, 1: vertex stencil i = idx
  int nloc = 0;
  bool direct = false;         // every local variable is type 0 or 3 (one global, coefficient 1)
  std::array<int, 14> type{};  // 0 direct, 1 joint output, 2 rest-length list, 3 skipped
  std::array<int, 14> m{};     // direct: global-list index; joint: first of its 9; list: first
  std::array<int, 14> k{};     // joint: output index (0..6) ; list: count
  std::array<int, 14> end{};   // joint: segment end
  std::vector<int> rlM;
  std::vector<double> rlC;
  std::vector<int> globals;
  // M*M: where the upper entry of (globals[a], globals[b]) goes: >= 0 a CSC value slot owned by this
  // segment alone, -1 nowhere (lower triangle), <= -2 entry -2 - slot of the segment's private
  // accumulator for slots other segments also touch (joint blocks, shared design variables).
  std::vector<int> slots;
  std::vector<int> gidx;  // M: gradient index (owned) or -1 - k (private accumulator entry k)
  // Joint-driven stencils without rest-length expansions (endBlock): their driven-driven and
  // driven-free Hessian entries are summed per segment end in the driven coordinates and mapped
  // through the joint-map Jacobian once per end (Assembly::endFree); jend is that end, ef[a] the
  // index of local a (type 0) in the end's free list.
  bool endBlock = false;
  int jend = -1;
  std::array<int, 14> ef{};
  // Direct and end-block stencils: (local a, gradient index) of the type-0 locals and (a + nloc b,
  // slot) of their type-0 pairs that have an upper-triangle slot (the scatter without branches).
  std::vector<std::pair<int, int>> gPlan, hPlan;
  int hOwned = 0;  // hPlan's first hOwned entries go straight into H (slot >= 0), the rest are shared
};

struct WeaveModel::Assembly {
  bool withDesign = false;
  int n = 0;  // matrix size
  Eigen::SparseMatrix<double> pattern;
  std::vector<std::vector<Stencil>> segStencils;          // per segment
  std::vector<std::array<std::vector<int>, 2>> jointSlots;  // per segment end: 81 slots (9x9), encoded as Stencil::slots
  // Per segment: the CSC slots / gradient indices it shares with other segments, and private
  // accumulators for them, summed into the result serially (segment order) after the parallel
  // pass. Every other slot is written by exactly one segment, directly into the result: no
  // thread-local copies of the matrix, and a result independent of the thread count.
  std::vector<std::vector<int>> sharedSlots, sharedGrad;
  mutable std::vector<std::vector<double>> privH, privG;
  std::vector<int> diagSlot;                               // per x index
  std::vector<std::array<int, 6>> sampleSlots;             // upper 3x3 of each sample vertex
  // Per segment end: the free globals the end-block stencils couple to the driven variables, the
  // slots of (joint DoF d, free f) at d * nf + f (encoded as Stencil::slots) and the gradient
  // indices of the 9 joint DoFs (encoded as Stencil::gidx).
  std::vector<std::array<std::vector<int>, 2>> endFree, endSlots;
  std::vector<std::array<std::array<int, 9>, 2>> jointGidx;
};

// ----------------------------------------------------------------------------------------------
WeaveModel::WeaveModel(const RibbonNetwork& network, int resolution, const WeaveMaterial& material)
    : m_network(network), m_material(material), m_n(resolution) {
  if (resolution < 5) throw std::invalid_argument("WeaveModel: resolution must be >= 5");
  if (!(material.width > 0) || !(material.thickness > 0))
    throw std::invalid_argument("WeaveModel: ribbon width and thickness must be positive");
  m_att.weight = 0;  // no attraction until setAttraction / setTarget
  buildInitialState();
}

WeaveModel::~WeaveModel() = default;
WeaveModel::WeaveModel(const WeaveModel&) = default;
WeaveModel& WeaveModel::operator=(const WeaveModel&) = default;

void WeaveModel::buildInitialState() {
  const int n = m_n;
  const auto& segs = m_network.segments();
  const auto& crs = m_network.crossings();
  const auto& nodes = m_network.graph().nodes;
  m_segs.assign(segs.size(), Segment());
  m_joints.assign(crs.size(), Joint());

  // Normal signs per (crossing, label): walk each ribbon keeping d2 continuous.
  std::vector<std::array<double, 2>> nsign(crs.size(), {{0.0, 0.0}});
  for (const auto& rb : m_network.ribbons()) {
    double prevSign = 1;
    Eigen::Vector3d prevN = Eigen::Vector3d::Zero();
    bool havePrev = false;
    auto visit = [&](int c, int label) {
      if (c < 0) return;
      const Eigen::Vector3d nc = crs[c].normal.normalized();
      double sgn = 1;
      if (havePrev) sgn = prevSign * (prevN.dot(nc) >= 0 ? 1.0 : -1.0);
      if (nsign[c][label] == 0) nsign[c][label] = sgn;
      prevSign = nsign[c][label];
      prevN = nc;
      havePrev = true;
    };
    for (int s : rb.segments) {
      visit(segs[s].startCrossing, segs[s].startLabel);
      visit(segs[s].endCrossing, segs[s].endLabel);
    }
  }

  // Joints: frame and initial DoFs.
  std::vector<std::array<double, 2>> jlen(crs.size(), {{0.0, 0.0}});
  for (size_t c = 0; c < crs.size(); ++c) {
    for (int X = 0; X < 2; ++X) {
      double best = std::numeric_limits<double>::infinity();
      for (int s : {crs[c].incoming[X], crs[c].outgoing[X]}) {
        if (s < 0) continue;
        best = std::min(best, (nodes[segs[s].endNode] - nodes[segs[s].startNode]).norm() / (n - 1));
      }
      jlen[c][X] = best;
    }
    for (int X = 0; X < 2; ++X)
      if (!std::isfinite(jlen[c][X])) jlen[c][X] = jlen[c][1 - X];
  }
  m_nx = 0;
  for (size_t s = 0; s < segs.size(); ++s) {
    Segment& sg = m_segs[s];
    const auto& rs = segs[s];
    sg.pos.resize(n + 1);
    sg.theta.assign(n, 0.0);
    sg.srcT.resize(n);
    sg.srcR.resize(n);
    sg.srcTwist.assign(n + 1, 0.0);
    sg.restLen.assign(n, 0.0);
    sg.restKappa.assign(n + 1, 0.0);
    sg.width.assign(n, m_material.width);
    sg.rho.assign(n, 1.0);
    const Eigen::Vector3d P0 = nodes[rs.startNode], P1 = nodes[rs.endNode];
    sg.initialL = (P1 - P0).norm();
    for (int i = 0; i <= n; ++i) {
      const double a = (i - 0.5) / (n - 1);
      sg.pos[i] = (1 - a) * P0 + a * P1;
    }
    const int cr[2] = {rs.startCrossing, rs.endCrossing};
    const int lb[2] = {rs.startLabel, rs.endLabel};
    for (int e = 0; e < 2; ++e) {
      SegEnd& se = sg.end[e];
      se.crossing = cr[e];
      se.label = lb[e];
      se.edge = e == 0 ? 0 : n - 1;
      if (se.crossing >= 0) {
        se.offset = crs[se.crossing].offsetSign(se.label) * 0.5 * m_material.thickness;
        se.normalSign = nsign[se.crossing][se.label] == 0 ? 1.0 : nsign[se.crossing][se.label];
        const auto& C = crs[se.crossing];
        if (C.incoming[se.label] >= 0 && C.outgoing[se.label] >= 0) sg.rho[se.edge] = 0.5;
      }
    }
    // DoF layout: free vertices, then free thetas
    sg.vdof.assign(n + 1, -1);
    sg.tdof.assign(n, -1);
    auto vertexFree = [&](int v) {
      if (sg.end[0].crossing >= 0 && v <= 1) return false;
      if (sg.end[1].crossing >= 0 && v >= n - 1) return false;
      return true;
    };
    for (int v = 0; v <= n; ++v)
      if (vertexFree(v)) {
        sg.vdof[v] = m_nx;
        m_nx += 3;
      }
    for (int j = 0; j < n; ++j) {
      const bool driven = (j == 0 && sg.end[0].crossing >= 0) || (j == n - 1 && sg.end[1].crossing >= 0);
      if (!driven) sg.tdof[j] = m_nx++;
    }
    updateStiffness(int(s));
  }
  m_jointOffset = m_nx;
  m_nx += 9 * int(crs.size());
  m_x = Eigen::VectorXd::Zero(m_nx);
  for (size_t c = 0; c < crs.size(); ++c) {
    const Eigen::Vector3d nrm = crs[c].normal.normalized();
    auto proj = [&](const Eigen::Vector3d& t) {
      Eigen::Vector3d p = t - t.dot(nrm) * nrm;
      if (p.norm() < 1e-12) p = anyPerpendicular(nrm);
      return Eigen::Vector3d(p.normalized());
    };
    const Eigen::Vector3d tA = proj(crs[c].tangent[0]), tB = proj(crs[c].tangent[1]);
    const double alpha = std::atan2(tA.cross(tB).dot(nrm), tA.dot(tB));
    Joint& jt = m_joints[c];
    jt.ns = nrm;
    jt.bs = (std::cos(alpha / 2) * tA + std::sin(alpha / 2) * nrm.cross(tA)).normalized();
    jt.target = crs[c].position;
    const int o = m_jointOffset + 9 * int(c);
    m_x.segment<3>(o) = crs[c].position;
    m_x[o + 6] = alpha;
    m_x[o + 7] = jlen[c][0];
    m_x[o + 8] = jlen[c][1];
  }
  // Terminal vertex positions from the joints (need no frames), then frames.
  for (auto& sg : m_segs)
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      JointEndConst jc{m_joints[se.crossing].bs, m_joints[se.crossing].ns, se.label, se.offset,
                       se.normalSign, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.0};
      const int o = m_jointOffset + 9 * se.crossing;
      V3<double> w(0.0, 0.0, 0.0), xa, xb;
      double th;
      jointMapT(jc, w, m_x[o + 6], m_x[o + 7 + se.label], xa, xb, th);
      const Eigen::Vector3d pos = m_x.segment<3>(o);
      const int a = se.edge;
      sg.pos[a] = pos + xa.val();
      sg.pos[a + 1] = pos + xb.val();
    }
  for (auto& sg : m_segs) {
    for (int j = 0; j < n; ++j) sg.srcT[j] = (sg.pos[j + 1] - sg.pos[j]).normalized();
    Eigen::Vector3d r = anyPerpendicular(sg.srcT[0]);
    if (sg.end[0].crossing >= 0) {
      const Eigen::Vector3d d2 = sg.end[0].normalSign * m_joints[sg.end[0].crossing].ns;
      const Eigen::Vector3d c = d2.cross(sg.srcT[0]);
      if (c.norm() > 1e-9) r = c.normalized();
    }
    sg.srcR[0] = r;
    for (int j = 1; j < n; ++j) {
      Eigen::Vector3d rj = parallelTransport(sg.srcT[j - 1], sg.srcT[j], sg.srcR[j - 1]);
      rj = (rj - rj.dot(sg.srcT[j]) * sg.srcT[j]).normalized();
      sg.srcR[j] = rj;
    }
    for (int i = 1; i < n; ++i) {
      VertexFrames fr{sg.srcT[i - 1], sg.srcR[i - 1], sg.srcT[i], sg.srcR[i], 0.0};
      sg.srcTwist[i] = referenceTwist(sg.srcT[i - 1], sg.srcT[i], fr);
    }
    // terminal thetas (start first, the end's branch chosen nearest the start), min-twist interior
    double th0 = 0, th1 = 0;
    bool has0 = false, has1 = false;
    for (int e = 0; e < 2; ++e) {
      SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      double cum = 0;
      for (int i = 1; i < n; ++i) cum += sg.srcTwist[i];
      se.sourceTheta = e == 0 ? 0.0 : (has0 ? th0 - cum : 0.0);
      JointEndConst jc{m_joints[se.crossing].bs, m_joints[se.crossing].ns, se.label, se.offset,
                       se.normalSign, sg.srcT[se.edge], sg.srcR[se.edge], se.sourceTheta};
      const int o = m_jointOffset + 9 * se.crossing;
      V3<double> w(0.0, 0.0, 0.0), xa, xb;
      double th;
      jointMapT(jc, w, m_x[o + 6], m_x[o + 7 + se.label], xa, xb, th);
      se.sourceTheta = th;
      if (e == 0) {
        th0 = th;
        has0 = true;
      } else {
        th1 = th;
        has1 = true;
      }
    }
    if (has0 && !has1) th1 = th0;
    if (has1 && !has0) th0 = th1;
    // theta_j + sum of reference twists up to j interpolates linearly between the ends
    double cum = 0;
    std::vector<double> cumTw(n, 0.0);
    for (int j = 1; j < n; ++j) {
      cum += sg.srcTwist[j];
      cumTw[j] = cum;
    }
    const double total = th1 - th0 + cumTw[n - 1];
    for (int j = 0; j < n; ++j) sg.theta[j] = th0 - cumTw[j] + total * double(j) / double(n - 1);
  }
  // free DoFs from the state
  for (auto& sg : m_segs) {
    for (int v = 0; v <= n; ++v)
      if (sg.vdof[v] >= 0) m_x.segment<3>(sg.vdof[v]) = sg.pos[v];
    for (int j = 0; j < n; ++j)
      if (sg.tdof[j] >= 0) m_x[sg.tdof[j]] = sg.theta[j];
  }
  // design: zero rest curvature, node-distance segment rest lengths
  buildRestLengthMap();
  const int S = int(m_segs.size());
  m_np = n * S;
  m_p = Eigen::VectorXd::Zero(m_np);
  for (int s = 0; s < S; ++s) m_p[(n - 1) * S + s] = m_segs[s].initialL;
  applyDesign();
  m_initMinRestLen = std::numeric_limits<double>::infinity();
  for (const auto& sg : m_segs)
    for (double l : sg.restLen) m_initMinRestLen = std::min(m_initMinRestLen, l);
  setDoFs(m_x);
  // l0: bounding box of all rod vertices
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& sg : m_segs)
    for (const auto& p : sg.pos) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  m_l0 = (hi - lo).norm();
  for (int s = 0; s < S; ++s)
    for (int v = 0; v <= n; ++v)
      if (m_segs[s].vdof[v] >= 0) m_samples.emplace_back(s, v);
  setAttraction(m_att);
}

void WeaveModel::buildRestLengthMap() {
  const int n = m_n;
  const auto& crs = m_network.crossings();
  for (size_t s = 0; s < m_segs.size(); ++s) {
    Segment& sg = m_segs[s];
    sg.restLenMap.assign(n, {});
    std::vector<std::pair<int, double>> jointEdge[2];
    int nj = 0;
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      ++nj;
      int ctrl = -1;
      double best = std::numeric_limits<double>::infinity();
      for (int o : {crs[se.crossing].incoming[se.label], crs[se.crossing].outgoing[se.label]}) {
        if (o < 0) continue;
        if (m_segs[o].initialL < best) {
          best = m_segs[o].initialL;
          ctrl = o;
        }
      }
      if (ctrl < 0) ctrl = int(s);
      jointEdge[e] = {{ctrl, 1.0 / (n - 1)}};
      sg.restLenMap[se.edge] = jointEdge[e];
    }
    const double nfi = (n - 1) - 0.5 * nj;
    std::vector<std::pair<int, double>> freeMap{{int(s), 1.0 / nfi}};
    for (int e = 0; e < 2; ++e)
      for (auto [c, w] : jointEdge[e]) {
        bool merged = false;
        for (auto& fm : freeMap)
          if (fm.first == c) {
            fm.second -= 0.5 * w / nfi;
            merged = true;
          }
        if (!merged) freeMap.emplace_back(c, -0.5 * w / nfi);
      }
    for (int j = 0; j < n; ++j) {
      const bool jointEdgeJ = (j == 0 && sg.end[0].crossing >= 0) || (j == n - 1 && sg.end[1].crossing >= 0);
      if (!jointEdgeJ) sg.restLenMap[j] = freeMap;
    }
  }
}

void WeaveModel::updateStiffness(int s) {
  Segment& sg = m_segs[s];
  sg.stiff.resize(m_n);
  for (int j = 0; j < m_n; ++j)
    sg.stiff[j] = ribbonStiffness(m_material.youngModulus, m_material.poisson, sg.width[j], m_material.thickness);
}

void WeaveModel::setEdgeWidths(int s, const std::vector<double>& w) {
  if (int(w.size()) != m_n) throw std::invalid_argument("setEdgeWidths: need one width per edge");
  m_segs[s].width = w;
  updateStiffness(s);
}
std::vector<double> WeaveModel::edgeWidths(int s) const { return m_segs[s].width; }

std::vector<int> WeaveModel::terminalLengthDofs() const {
  std::vector<int> r;
  for (int c = 0; c < numCrossings(); ++c) {
    r.push_back(crossingDofOffset(c) + 7);
    r.push_back(crossingDofOffset(c) + 8);
  }
  return r;
}

void WeaveModel::applyDesign() {
  const int n = m_n, S = int(m_segs.size());
  for (int s = 0; s < S; ++s) {
    Segment& sg = m_segs[s];
    for (int i = 1; i < n; ++i) sg.restKappa[i] = m_p[(n - 1) * s + (i - 1)];
    for (int j = 0; j < n; ++j) {
      double l = 0;
      for (auto [c, w] : sg.restLenMap[j]) l += w * m_p[(n - 1) * S + c];
      sg.restLen[j] = l;
    }
  }
}

void WeaveModel::setDesign(const Eigen::VectorXd& p) {
  if (p.size() != m_np) throw std::invalid_argument("setDesign: wrong size");
  m_p = p;
  applyDesign();
}

void WeaveModel::applyJoints() {
  forEachSegmentOn(m_threads, m_segs, [&](Segment& sg) {
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = sg.end[e];
      if (se.crossing < 0) continue;
      const Joint& jt = m_joints[se.crossing];
      JointEndConst jc{jt.bs, jt.ns, se.label, se.offset, se.normalSign, sg.srcT[se.edge], sg.srcR[se.edge],
                       se.sourceTheta};
      const int o = m_jointOffset + 9 * se.crossing;
      V3<double> w(m_x[o + 3], m_x[o + 4], m_x[o + 5]), xa, xb;
      double th;
      jointMapT(jc, w, m_x[o + 6], m_x[o + 7 + se.label], xa, xb, th);
      const Eigen::Vector3d pos = m_x.segment<3>(o);
      sg.pos[se.edge] = pos + xa.val();
      sg.pos[se.edge + 1] = pos + xb.val();
      sg.theta[se.edge] = th;
    }
  });
}

void WeaveModel::setDoFs(const Eigen::VectorXd& x) {
  if (x.size() != m_nx) throw std::invalid_argument("setDoFs: wrong size");
  m_x = x;
  forEachSegmentOn(m_threads, m_segs, [&](Segment& sg) {
    for (int v = 0; v <= m_n; ++v)
      if (sg.vdof[v] >= 0) sg.pos[v] = m_x.segment<3>(sg.vdof[v]);
    for (int j = 0; j < m_n; ++j)
      if (sg.tdof[j] >= 0) sg.theta[j] = m_x[sg.tdof[j]];
  });
  applyJoints();
  if (m_surface && !m_att.holdClosestPointsFixed) updateClosestPoints();
}

double WeaveModel::energy(const Eigen::VectorXd& x, const Eigen::VectorXd& p) {
  setDesign(p);
  setDoFs(x);
  return energy();
}

WeaveModel::JointMapDerivs WeaveModel::jointMap(int s, int e) const {
  // Forward AD in the four joint variables the map is nonlinear in (omega, alpha); the terminal
  // edge length enters linearly (x_a, x_b = pos + off -/+ len t / 2, theta independent of it), so its
  // derivatives are written out.
  using D = Dual2<4>;
  const Segment& sg = m_segs[s];
  const SegEnd& se = sg.end[e];
  JointMapDerivs r;
  r.J.setZero();
  for (auto& h : r.H) h.setZero();
  if (se.crossing < 0) return r;
  const Joint& jt = m_joints[se.crossing];
  JointEndConst jc{jt.bs, jt.ns, se.label, se.offset, se.normalSign, sg.srcT[se.edge], sg.srcR[se.edge],
                   se.sourceTheta};
  const int o = m_jointOffset + 9 * se.crossing;
  const V3<D> w(D::variable(m_x[o + 3], 0), D::variable(m_x[o + 4], 1), D::variable(m_x[o + 5], 2));
  const D alpha = D::variable(m_x[o + 6], 3);
  const double len = m_x[o + 7 + se.label];
  V3<D> t, off;
  D th;
  jointMapFrame(jc, w, alpha, t, off, th);
  const D* tk[3] = {&t.x, &t.y, &t.z};
  const D* ok[3] = {&off.x, &off.y, &off.z};
  const int lc = 7 + se.label;  // column of len_X among the 9 joint DoFs
  for (int k = 0; k < 6; ++k) {
    const double sg2 = k < 3 ? -0.5 : 0.5;
    const D& tt = *tk[k % 3];
    const D& oo = *ok[k % 3];
    r.y[k] = m_x[o + (k % 3)] + oo.v + sg2 * len * tt.v;
    r.J(k, k % 3) = 1.0;
    for (int a = 0; a < 4; ++a) r.J(k, 3 + a) = oo.g[a] + sg2 * len * tt.g[a];
    r.J(k, lc) = sg2 * tt.v;
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) r.H[k](3 + a, 3 + b) = oo.hess(a, b) + sg2 * len * tt.hess(a, b);
      r.H[k](3 + a, lc) = r.H[k](lc, 3 + a) = sg2 * tt.g[a];
    }
  }
  r.y[6] = th.v;
  for (int a = 0; a < 4; ++a) {
    r.J(6, 3 + a) = th.g[a];
    for (int b = 0; b < 4; ++b) r.H[6](3 + a, 3 + b) = th.hess(a, b);
  }
  return r;
}

void WeaveModel::updateSourceFrames() {
  const int n = m_n;
  // per segment independent (its own frames and end angles): parallel over segments, the same
  // result for any thread count
  forEachSegmentOn(m_threads, m_segs, [&](Segment& sg) {
    thread_local std::vector<double> tw;
    thread_local std::vector<Eigen::Vector3d> t;
    tw.assign(n + 1, 0.0);
    t.resize(n);
    for (int j = 0; j < n; ++j) t[j] = (sg.pos[j + 1] - sg.pos[j]).normalized();
    for (int i = 1; i < n; ++i) tw[i] = referenceTwist(t[i - 1], t[i], vertexFrames(sg, i));
    for (int j = 0; j < n; ++j) {
      Eigen::Vector3d r = parallelTransport(sg.srcT[j], t[j], sg.srcR[j]);
      r = (r - r.dot(t[j]) * t[j]).normalized();
      sg.srcT[j] = t[j];
      sg.srcR[j] = r;
    }
    for (int i = 1; i < n; ++i) sg.srcTwist[i] = tw[i];
    for (auto& se : sg.end)
      if (se.crossing >= 0) se.sourceTheta = sg.theta[se.edge];
  });
  for (int c = 0; c < numCrossings(); ++c) {
    const int o = crossingDofOffset(c);
    const V3<double> w(m_x[o + 3], m_x[o + 4], m_x[o + 5]);
    Joint& jt = m_joints[c];
    Eigen::Vector3d ns = rotate(w, V3<double>(jt.ns)).val().normalized();
    Eigen::Vector3d bs = rotate(w, V3<double>(jt.bs)).val();
    bs = (bs - bs.dot(ns) * ns).normalized();
    jt.ns = ns;
    jt.bs = bs;
    m_x.segment<3>(o + 3).setZero();
  }
  setDoFs(m_x);
}

Eigen::Vector3d WeaveModel::crossingPosition(int c) const { return m_x.segment<3>(crossingDofOffset(c)); }
Eigen::Vector3d WeaveModel::crossingNormal(int c) const {
  const int o = crossingDofOffset(c);
  return rotate(V3<double>(m_x[o + 3], m_x[o + 4], m_x[o + 5]), V3<double>(m_joints[c].ns)).val();
}

VertexFrames WeaveModel::vertexFrames(const Segment& sg, int i) const {
  return VertexFrames{sg.srcT[i - 1], sg.srcR[i - 1], sg.srcT[i], sg.srcR[i], sg.srcTwist[i]};
}
VertexStiffness WeaveModel::vertexStiffness(const Segment& sg, int i) const {
  const auto& a = sg.stiff[i - 1];
  const auto& b = sg.stiff[i];
  return VertexStiffness{0.5 * (a.bendInPlane + b.bendInPlane), 0.5 * (a.bendOutOfPlane + b.bendOutOfPlane),
                         0.5 * (a.twist + b.twist)};
}

double WeaveModel::segmentEnergy(int s, int which) const {
  const Segment& sg = m_segs[s];
  double E = 0;
  if (which == 0 || which == 1)
    for (int j = 0; j < m_n; ++j) {
      Vec7 v;
      v << sg.pos[j], sg.pos[j + 1], sg.restLen[j];
      E += stretchEnergy(v, sg.stiff[j].stretch, sg.rho[j]);
    }
  if (which != 1) {
    const VertexTerms terms = which == 2 ? VertexTerms::Bend : which == 3 ? VertexTerms::Twist : VertexTerms::Both;
    for (int i = 1; i < m_n; ++i) {
      Vec14 v;
      v << sg.pos[i - 1], sg.pos[i], sg.pos[i + 1], sg.theta[i - 1], sg.theta[i], sg.restLen[i - 1], sg.restLen[i],
          sg.restKappa[i];
      E += vertexEnergy(v, vertexFrames(sg, i), vertexStiffness(sg, i), terms);
    }
  }
  return E;
}

namespace {
// Sum of f(s) over the segments: evaluated in parallel, summed in segment order, so the value does
// not depend on the thread count or the scheduling (the line search compares energies that differ
// by little more than round-off near convergence).
template <class F>
double reduceSegments(int threads, int S, F&& f) {
  std::vector<double> parts(size_t(S), 0.0);
  runParallel(threads, [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, S, 4), [&](const tbb::blocked_range<int>& r) {
      for (int s = r.begin(); s < r.end(); ++s) parts[size_t(s)] = f(s);
    });
  });
  double E = 0;
  for (double v : parts) E += v;
  return E;
}
}  // namespace

double WeaveModel::elasticEnergy() const {
  return reduceSegments(m_threads, numSegments(), [&](int s) { return segmentEnergy(s, 0); });
}
double WeaveModel::stretchingEnergy() const {
  return reduceSegments(m_threads, numSegments(), [&](int s) { return segmentEnergy(s, 1); });
}
double WeaveModel::bendingEnergy() const {
  return reduceSegments(m_threads, numSegments(), [&](int s) { return segmentEnergy(s, 2); });
}
double WeaveModel::twistingEnergy() const {
  return reduceSegments(m_threads, numSegments(), [&](int s) { return segmentEnergy(s, 3); });
}

double WeaveModel::segmentElasticEnergy(int s) const { return segmentEnergy(s, 0); }

void WeaveModel::segmentEndGradients(int s, Eigen::Matrix<double, 7, 1> g[2]) const {
  const Segment& sg = m_segs[s];
  const int n = m_n;
  for (int e = 0; e < 2; ++e) {
    g[e].setZero();
    if (sg.end[e].crossing < 0) continue;
    const int a = sg.end[e].edge;  // driven: vertices a, a+1 and theta a
    auto addVertex = [&](int v, const double* gv) {
      if (v == a || v == a + 1) g[e].segment<3>(3 * (v - a)) += Eigen::Vector3d(gv[0], gv[1], gv[2]);
    };
    for (int j = std::max(0, a - 1); j <= std::min(n - 1, a + 1); ++j) {
      Vec7 v, gl;
      Mat7 Hl;
      v << sg.pos[j], sg.pos[j + 1], sg.restLen[j];
      stretchEnergy(v, sg.stiff[j].stretch, sg.rho[j], gl, Hl);
      addVertex(j, &gl[0]);
      addVertex(j + 1, &gl[3]);
    }
    for (int i = std::max(1, a - 1); i <= std::min(n - 1, a + 2); ++i) {
      Vec14 v, gl;
      Mat14 Hl;
      v << sg.pos[i - 1], sg.pos[i], sg.pos[i + 1], sg.theta[i - 1], sg.theta[i], sg.restLen[i - 1],
          sg.restLen[i], sg.restKappa[i];
      vertexEnergy(v, vertexFrames(sg, i), vertexStiffness(sg, i), gl, Hl);
      for (int k = 0; k < 3; ++k) addVertex(i - 1 + k, &gl[3 * k]);
      if (i - 1 == a) g[e][6] += gl[9];
      if (i == a) g[e][6] += gl[10];
    }
  }
}

bool WeaveModel::sourceFramesCurrent() const {
  for (int c = 0; c < numCrossings(); ++c)
    if (m_x.segment<3>(crossingDofOffset(c) + 3).squaredNorm() != 0.0) return false;
  for (const auto& sg : m_segs)
    for (int j = 0; j < m_n; ++j)
      if (((sg.pos[j + 1] - sg.pos[j]).normalized() - sg.srcT[j]).norm() > 1e-12) return false;
  return true;
}

std::vector<WeaveModel::CrossingForce> WeaveModel::crossingForces(int label) const {
  if (label != kLabelA && label != kLabelB) throw std::invalid_argument("crossingForces: label must be A or B");
  if (!sourceFramesCurrent()) {
    WeaveModel centred(*this);
    centred.updateSourceFrames();
    if (!centred.sourceFramesCurrent()) throw std::logic_error("crossingForces: source frames did not update");
    return centred.crossingForces(label);
  }
  const int S = numSegments();
  std::vector<Eigen::Matrix<double, 9, 1>> gj(numCrossings(), Eigen::Matrix<double, 9, 1>::Zero());
  std::vector<std::array<Eigen::Matrix<double, 9, 1>, 2>> perEnd(S);
  runParallel(m_threads, [&] {
    tbb::parallel_for(0, S, [&](int s) {
      Eigen::Matrix<double, 7, 1> g7[2];
      segmentEndGradients(s, g7);
      for (int e = 0; e < 2; ++e) {
        perEnd[s][e].setZero();
        const SegEnd& se = m_segs[s].end[e];
        if (se.crossing < 0 || se.label != label) continue;
        perEnd[s][e] = jointMap(s, e).J.transpose() * g7[e];
      }
    });
  });
  for (int s = 0; s < S; ++s)
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = m_segs[s].end[e];
      if (se.crossing >= 0 && se.label == label) gj[se.crossing] += perEnd[s][e];
    }
  const auto& crs = m_network.crossings();
  std::vector<CrossingForce> out(numCrossings());
  for (int c = 0; c < numCrossings(); ++c) {
    CrossingForce& f = out[c];
    f.force = -gj[c].head<3>();
    f.torque = -gj[c].segment<3>(3);
    const double sA = crs[c].type == CrossingType::AOverB ? 1.0 : -1.0;
    const double sgn = label == kLabelA ? sA : -sA;
    f.normal = sgn * crossingNormal(c).dot(f.force);
    f.tangential = std::sqrt(std::max(0.0, f.force.squaredNorm() - f.normal * f.normal));
  }
  return out;
}

double WeaveModel::attractionEnergy() const {
  if (m_att.weight == 0) return 0;
  double E = 0;
  for (int c = 0; c < numCrossings(); ++c)
    E += m_joints[c].weight * (m_x.segment<3>(crossingDofOffset(c)) - m_joints[c].target).squaredNorm();
  if (m_surface && m_sampleWeight > 0)
    for (size_t i = 0; i < m_samples.size(); ++i)
      E += m_sampleWeight * (m_segs[m_samples[i].first].pos[m_samples[i].second] - m_closest[i]).squaredNorm();
  return 0.5 * m_att.weight / (m_l0 * m_l0) * E;
}

double WeaveModel::energy() const { return elasticEnergy() + attractionEnergy(); }

// ---------------------------------------------------------------------------------------------
void WeaveModel::setAttraction(const AttractionSettings& st) {
  m_att = st;
  computeSampleWeights();
}

void WeaveModel::setTarget(std::shared_ptr<const SurfaceQuery> surface, const AttractionSettings& st) {
  m_surface = std::move(surface);
  m_att = st;
  updateClosestPoints();
  computeSampleWeights();
}

void WeaveModel::setCrossingTargets(const std::vector<Eigen::Vector3d>& t) {
  if (int(t.size()) != numCrossings()) throw std::invalid_argument("setCrossingTargets: wrong size");
  for (int c = 0; c < numCrossings(); ++c) m_joints[c].target = t[c];
}

void WeaveModel::computeSampleWeights() {
  const auto& crs = m_network.crossings();
  std::set<int> features(m_att.featureCrossings.begin(), m_att.featureCrossings.end());
  const bool useFeatures = m_att.featureMultiplier != 1.0 || !features.empty();
  if (useFeatures)
    for (int c = 0; c < numCrossings(); ++c)
      if (crs[c].valence == 2) features.insert(c);
  double denom = 0;
  for (int c = 0; c < numCrossings(); ++c) denom += features.count(c) ? m_att.featureMultiplier : 1.0;
  const double jw = m_surface ? m_att.jointWeight : 1.0;
  for (int c = 0; c < numCrossings(); ++c)
    m_joints[c].weight = jw * (features.count(c) ? m_att.featureMultiplier : 1.0) / (3.0 * denom);
  m_sampleWeight = (m_surface && !m_samples.empty()) ? (1.0 - m_att.jointWeight) / (3.0 * m_samples.size()) : 0.0;
}

void WeaveModel::updateClosestPoints() {
  if (!m_surface) return;
  std::vector<Eigen::Vector3d> pts(m_samples.size());
  for (size_t i = 0; i < m_samples.size(); ++i) pts[i] = m_segs[m_samples[i].first].pos[m_samples[i].second];
  const auto cps = m_surface->closest(pts, m_threads);
  m_closest.resize(cps.size());
  m_closestInfo.resize(cps.size());
  for (size_t i = 0; i < cps.size(); ++i) {
    m_closest[i] = cps[i].point;
    m_closestInfo[i] = {cps[i].featureDim, cps[i].direction};
  }
}

// ---------------------------------------------------------------------------------------------
namespace {
int findSlot(const Eigen::SparseMatrix<double>& P, int r, int c) {
  if (r > c) std::swap(r, c);
  const int* inner = P.innerIndexPtr();
  const int b = P.outerIndexPtr()[c], e = P.outerIndexPtr()[c + 1];
  const int* it = std::lower_bound(inner + b, inner + e, r);
  if (it == inner + e || *it != r) throw std::logic_error("WeaveModel: sparsity slot missing");
  return int(it - inner);
}
}  // namespace

void WeaveModel::buildAssembly(bool withDesign) const {
  auto as = std::make_shared<Assembly>();
  as->withDesign = withDesign;
  as->n = m_nx + (withDesign ? m_np : 0);
  const int n = m_n, S = numSegments();
  as->segStencils.resize(S);
  as->jointSlots.resize(S);
  std::vector<std::vector<int>> cols(as->n);
  auto addPairs = [&](const std::vector<int>& g) {
    for (int a : g)
      for (int b : g)
        if (a <= b) cols[b].push_back(a);
  };
  for (int s = 0; s < S; ++s) {
    const Segment& sg = m_segs[s];
    auto& list = as->segStencils[s];
    for (int kind = 0; kind < 2; ++kind) {
      const int count = kind == 0 ? n : n - 1;
      for (int q = 0; q < count; ++q) {
        Stencil st;
        st.seg = s;
        st.kind = kind;
        st.idx = kind == 0 ? q : q + 1;
        auto globalIndex = [&](int g) {
          for (size_t m = 0; m < st.globals.size(); ++m)
            if (st.globals[m] == g) return int(m);
          st.globals.push_back(g);
          return int(st.globals.size() - 1);
        };
        int a = 0;
        auto addVertex = [&](int v) {
          for (int c = 0; c < 3; ++c, ++a) {
            if (sg.vdof[v] >= 0) {
              st.type[a] = 0;
              st.m[a] = globalIndex(sg.vdof[v] + c);
            } else {
              const int e = v <= 1 ? 0 : 1;
              const int o = m_jointOffset + 9 * sg.end[e].crossing;
              int first = -1;
              for (int d = 0; d < 9; ++d) {
                const int mm = globalIndex(o + d);
                if (d == 0) first = mm;
              }
              st.type[a] = 1;
              st.m[a] = first;
              st.end[a] = e;
              st.k[a] = (v == sg.end[e].edge ? 0 : 3) + c;
            }
          }
        };
        auto addTheta = [&](int j) {
          if (sg.tdof[j] >= 0) {
            st.type[a] = 0;
            st.m[a] = globalIndex(sg.tdof[j]);
          } else {
            const int e = j == 0 ? 0 : 1;
            const int o = m_jointOffset + 9 * sg.end[e].crossing;
            int first = -1;
            for (int d = 0; d < 9; ++d) {
              const int mm = globalIndex(o + d);
              if (d == 0) first = mm;
            }
            st.type[a] = 1;
            st.m[a] = first;
            st.end[a] = e;
            st.k[a] = 6;
          }
          ++a;
        };
        auto addRestLen = [&](int j) {
          if (!withDesign) {
            st.type[a++] = 3;
            return;
          }
          st.type[a] = 2;
          st.m[a] = int(st.rlM.size());
          st.k[a] = int(sg.restLenMap[j].size());
          for (auto [c, w] : sg.restLenMap[j]) {
            st.rlM.push_back(globalIndex(m_nx + (n - 1) * S + c));
            st.rlC.push_back(w);
          }
          ++a;
        };
        if (kind == 0) {
          addVertex(st.idx);
          addVertex(st.idx + 1);
          addRestLen(st.idx);
        } else {
          const int i = st.idx;
          addVertex(i - 1);
          addVertex(i);
          addVertex(i + 1);
          addTheta(i - 1);
          addTheta(i);
          addRestLen(i - 1);
          addRestLen(i);
          if (withDesign) {
            st.type[a] = 0;
            st.m[a] = globalIndex(m_nx + (n - 1) * s + (i - 1));
          } else {
            st.type[a] = 3;
          }
          ++a;
        }
        // a joint block must be contiguous: globalIndex adds the 9 DoFs in one go the first time
        st.nloc = a;
        st.direct = true;
        for (int q = 0; q < a; ++q) st.direct = st.direct && (st.type[q] == 0 || st.type[q] == 3);
        addPairs(st.globals);
        list.push_back(std::move(st));
      }
    }
    for (int e = 0; e < 2; ++e) {
      if (sg.end[e].crossing < 0) continue;
      std::vector<int> g;
      for (int d = 0; d < 9; ++d) g.push_back(m_jointOffset + 9 * sg.end[e].crossing + d);
      addPairs(g);
    }
  }
  // pattern
  std::vector<int> outer(as->n + 1, 0);
  std::vector<int> inner;
  for (int c = 0; c < as->n; ++c) {
    auto& v = cols[c];
    v.push_back(c);  // always a diagonal
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    outer[c + 1] = outer[c] + int(v.size());
    inner.insert(inner.end(), v.begin(), v.end());
  }
  std::vector<double> zeros(inner.size(), 0.0);
  as->pattern = Eigen::Map<const Eigen::SparseMatrix<double>>(as->n, as->n, int(inner.size()), outer.data(),
                                                                inner.data(), zeros.data());
  // The per-segment passes below write only their segment's stencils and lists (and read the
  // pattern), so they run in parallel over segments (the result does not depend on the schedule).
  auto forSegments = [&](auto&& f) {
    runParallel(m_threads, [&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, S, 4), [&](const tbb::blocked_range<int>& r) {
        for (int s = r.begin(); s < r.end(); ++s) f(s);
      });
    });
  };
  forSegments([&](int s) {
    for (auto& st : as->segStencils[s]) {
      const int M = int(st.globals.size());
      st.slots.resize(M * M);
      for (int a = 0; a < M; ++a)
        for (int b = 0; b < M; ++b)
          st.slots[a * M + b] =
              st.globals[a] <= st.globals[b] ? findSlot(as->pattern, st.globals[a], st.globals[b]) : -1;
    }
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = m_segs[s].end[e];
      if (se.crossing < 0) continue;
      auto& js = as->jointSlots[s][e];
      js.resize(81);
      const int o = m_jointOffset + 9 * se.crossing;
      for (int a = 0; a < 9; ++a)
        for (int b = 0; b < 9; ++b) js[a * 9 + b] = findSlot(as->pattern, o + a, o + b);
    }
  });
  // end blocks (see Stencil::endBlock)
  as->endFree.assign(S, {});
  as->endSlots.assign(S, {});
  as->jointGidx.assign(S, {});
  forSegments([&](int s) {
    for (auto& st : as->segStencils[s]) {
      if (st.direct) continue;
      bool eligible = true;
      int e = -1;
      for (int a = 0; a < st.nloc; ++a) {
        if (st.type[a] == 2) eligible = false;
        if (st.type[a] == 1) {
          if (e >= 0 && st.end[a] != e) eligible = false;
          e = st.end[a];
        }
      }
      if (!eligible || e < 0) continue;
      if (as->endFree[s][e].size() + 14 > 32) continue;  // the fixed-capacity end buffers
      st.endBlock = true;
      st.jend = e;
      auto& fl = as->endFree[s][e];
      for (int a = 0; a < st.nloc; ++a) {
        if (st.type[a] != 0) continue;
        const int gl = st.globals[st.m[a]];
        auto it = std::find(fl.begin(), fl.end(), gl);
        st.ef[a] = int(it - fl.begin());
        if (it == fl.end()) fl.push_back(gl);
      }
    }
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = m_segs[s].end[e];
      if (se.crossing < 0) continue;
      const int o = m_jointOffset + 9 * se.crossing;
      const auto& fl = as->endFree[s][e];
      auto& sl = as->endSlots[s][e];
      sl.resize(9 * fl.size());
      for (int d = 0; d < 9; ++d)
        for (size_t f = 0; f < fl.size(); ++f) sl[d * fl.size() + f] = findSlot(as->pattern, o + d, fl[f]);
    }
  });
  // ownership: a slot (gradient index) touched by the stencils/joint blocks of one segment only is
  // written directly; the others go through the segments' private accumulators
  {
    const int nnz = int(as->pattern.nonZeros());
    std::vector<int> ownerH(nnz, -1), ownerG(as->n, -1);
    auto claim = [](std::vector<int>& owner, int i, int s) {
      if (owner[i] == -1) owner[i] = s;
      else if (owner[i] != s) owner[i] = -2;
    };
    for (int s = 0; s < S; ++s) {
      for (const auto& st : as->segStencils[s]) {
        for (int sl : st.slots)
          if (sl >= 0) claim(ownerH, sl, s);
        for (int gi : st.globals) claim(ownerG, gi, s);
      }
      for (int e = 0; e < 2; ++e)
        for (int sl : as->jointSlots[s][e]) claim(ownerH, sl, s);
    }
    as->sharedSlots.assign(S, {});
    as->sharedGrad.assign(S, {});
    forSegments([&](int s) {
      std::map<int, int> hIndex, gIndex;
      auto privSlot = [&](int sl) {
        if (sl < 0 || ownerH[sl] != -2) return sl;
        auto it = hIndex.find(sl);
        if (it == hIndex.end()) {
          it = hIndex.emplace(sl, int(as->sharedSlots[s].size())).first;
          as->sharedSlots[s].push_back(sl);
        }
        return -2 - it->second;
      };
      for (auto& st : as->segStencils[s]) {
        for (int& sl : st.slots) sl = privSlot(sl);
        st.gidx.resize(st.globals.size());
        for (size_t m = 0; m < st.globals.size(); ++m) {
          const int gi = st.globals[m];
          if (ownerG[gi] != -2) {
            st.gidx[m] = gi;
            continue;
          }
          auto it = gIndex.find(gi);
          if (it == gIndex.end()) {
            it = gIndex.emplace(gi, int(as->sharedGrad[s].size())).first;
            as->sharedGrad[s].push_back(gi);
          }
          st.gidx[m] = -1 - it->second;
        }
      }
      for (int e = 0; e < 2; ++e) {
        for (int& sl : as->jointSlots[s][e]) sl = privSlot(sl);
        for (int& sl : as->endSlots[s][e]) sl = privSlot(sl);
        const SegEnd& se = m_segs[s].end[e];
        if (se.crossing < 0) continue;
        for (int d = 0; d < 9; ++d) {
          const int gi = m_jointOffset + 9 * se.crossing + d;
          if (ownerG[gi] != -2) {
            as->jointGidx[s][e][d] = gi;
            continue;
          }
          auto it = gIndex.find(gi);
          if (it == gIndex.end()) {
            it = gIndex.emplace(gi, int(as->sharedGrad[s].size())).first;
            as->sharedGrad[s].push_back(gi);
          }
          as->jointGidx[s][e][d] = -1 - it->second;
        }
      }
    });
    as->privH.resize(S);
    as->privG.resize(S);
    for (int s = 0; s < S; ++s) {
      as->privH[s].assign(as->sharedSlots[s].size(), 0.0);
      as->privG[s].assign(as->sharedGrad[s].size(), 0.0);
    }
  }
  as->diagSlot.resize(m_nx);
  for (int i = 0; i < m_nx; ++i) as->diagSlot[i] = findSlot(as->pattern, i, i);
  as->sampleSlots.resize(m_samples.size());
  for (size_t i = 0; i < m_samples.size(); ++i) {
    const int d = m_segs[m_samples[i].first].vdof[m_samples[i].second];
    int k = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = a; b < 3; ++b) as->sampleSlots[i][k++] = findSlot(as->pattern, d + a, d + b);
  }
  forSegments([&](int s) {
    for (auto& st : as->segStencils[s]) {
      if (!st.direct && !st.endBlock) continue;
      const int M = int(st.globals.size());
      for (int a = 0; a < st.nloc; ++a) {
        if (st.type[a] != 0) continue;
        st.gPlan.emplace_back(a, st.gidx[st.m[a]]);
        for (int b = 0; b < st.nloc; ++b) {
          if (st.type[b] != 0) continue;
          const int sl = st.slots[st.m[a] * M + st.m[b]];
          if (sl != -1) st.hPlan.emplace_back(a + st.nloc * b, sl);
        }
      }
      // in memory order of the Hessian values (each slot appears once per stencil, so the sums
      // do not change)
      std::stable_sort(st.hPlan.begin(), st.hPlan.end(), [](const auto& x, const auto& y) { return x.second < y.second; });
      // the owned slots first (in slot order), then the shared ones: the scatter loop over the
      // owned ones needs no branch (each slot appears once per stencil, so the sums are unchanged)
      st.hOwned = int(std::stable_partition(st.hPlan.begin(), st.hPlan.end(),
                                            [](const auto& x) { return x.second >= 0; }) -
                      st.hPlan.begin());
      // the plans replace the M x M slot table of these stencils (only the expansion path of the
      // other stencils reads it): give the memory back for the arrays allocated after this
      // (first touches of fresh pages are expensive here, docs/sim.md §8.7)
      std::vector<int>().swap(st.slots);
    }
  });
  (withDesign ? m_asmFull.p : m_asmX.p) = as;
}

void WeaveModel::assemble(bool withDesign, Eigen::VectorXd* gOut, Eigen::SparseMatrix<double>* HOut) const {
  auto& asmPtr = withDesign ? m_asmFull.p : m_asmX.p;
  if (!asmPtr) buildAssembly(withDesign);
  const Assembly& as = *asmPtr;
  const int S = numSegments();
  const int nnz = int(as.pattern.nonZeros());
  const bool wantH = HOut != nullptr;

  Eigen::VectorXd g = Eigen::VectorXd::Zero(as.n);
  if (wantH && (HOut->rows() != as.n || HOut->nonZeros() != nnz || !HOut->isCompressed())) *HOut = as.pattern;
  double* h = wantH ? HOut->valuePtr() : nullptr;
  if (wantH) std::fill(h, h + nnz, 0.0);
  double* gp = g.data();

  runParallel(m_threads, [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, S, 2), [&](const tbb::blocked_range<int>& range) {
      for (int s = range.begin(); s < range.end(); ++s) {
        const Segment& sg = m_segs[s];
        // the joint maps of this segment's ends, computed here (only this segment uses them; a
        // separate pass over all ends wrote and re-read 5 KB per end through memory)
        JointMapDerivs jm[2];
        for (int e = 0; e < 2; ++e)
          if (sg.end[e].crossing >= 0) jm[e] = jointMap(s, e);
        double* ph = as.privH[s].data();
        double* pg = as.privG[s].data();
        std::fill(as.privH[s].begin(), as.privH[s].end(), 0.0);
        std::fill(as.privG[s].begin(), as.privG[s].end(), 0.0);
        auto addH = [&](int slot, double v) {
          if (slot >= 0) h[slot] += v;
          else if (slot < -1) ph[-2 - slot] += v;
        };
        auto addG = [&](int gi, double v) {
          if (gi >= 0) gp[gi] += v;
          else pg[-1 - gi] += v;
        };
        Eigen::Matrix<double, 7, 1> gEnd[2];
        gEnd[0].setZero();
        gEnd[1].setZero();
        // end blocks: driven-driven (7 x 7) and driven-free (7 x nf) sums in the driven coordinates
        Eigen::Matrix<double, 7, 7> Hdd[2];
        Eigen::Matrix<double, 7, Eigen::Dynamic, 0, 7, 32> Hdf[2];
        bool endGradDone[2] = {false, false};
        Eigen::Matrix<double, 7, 1> gEndB[2];
        gEndB[0].setZero();
        gEndB[1].setZero();
        for (int e = 0; e < 2; ++e) {
          Hdd[e].setZero();
          Hdf[e].setZero(7, Eigen::Index(as.endFree[s][e].size()));
        }
        Vec7 g7;
        Mat7 H7;
        Vec14 g14;
        Mat14 H14;
        for (const Stencil& st : as.segStencils[s]) {
          const double* gl;  // local gradient
          const double* Hd;  // local Hessian, column-major nloc x nloc
          if (st.kind == 0) {
            const int j = st.idx;
            Vec7 v;
            v << sg.pos[j], sg.pos[j + 1], sg.restLen[j];
            stretchEnergy(v, sg.stiff[j].stretch, sg.rho[j], g7, H7);
            gl = g7.data();
            Hd = H7.data();
          } else {
            const int i = st.idx;
            Vec14 v;
            v << sg.pos[i - 1], sg.pos[i], sg.pos[i + 1], sg.theta[i - 1], sg.theta[i], sg.restLen[i - 1],
                sg.restLen[i], sg.restKappa[i];
            // x-only assembly: the design rows/columns (type-3 locals) are never read
            if (as.withDesign) vertexEnergy(v, vertexFrames(sg, i), vertexStiffness(sg, i), g14, H14);
            else vertexEnergyStateDerivs(v, vertexFrames(sg, i), vertexStiffness(sg, i), g14, H14);
            gl = g14.data();
            Hd = H14.data();
          }
          const int ld = st.nloc;
          auto H = [Hd, ld](int a, int b) { return Hd[a + ld * b]; };
          if (st.direct || st.endBlock) {
            // the type-0 locals (one global each, coefficient 1): scatter directly
            for (const auto& [a, gi] : st.gPlan) addG(gi, gl[a]);
            if (wantH) {
              const std::pair<int, int>* hp = st.hPlan.data();
              const int no = st.hOwned, nt = int(st.hPlan.size());
              double* const hv = h;
              for (int q = 0; q < no; ++q) hv[hp[q].second] += Hd[hp[q].first];
              for (int q = no; q < nt; ++q) addH(hp[q].second, Hd[hp[q].first]);
            }
            if (st.direct) continue;
          }
          if (st.endBlock) {
            const int e = st.jend;
            for (int a = 0; a < st.nloc; ++a) {
              if (st.type[a] == 1) {
                const int ka = st.k[a];
                gEnd[e][ka] += gl[a];
                gEndB[e][ka] += gl[a];
                if (!wantH) continue;
                for (int b = 0; b < st.nloc; ++b) {
                  if (st.type[b] == 0) Hdf[e](ka, st.ef[b]) += H(a, b);
                  else if (st.type[b] == 1) Hdd[e](ka, st.k[b]) += H(a, b);
                }
              }
            }
            endGradDone[e] = true;
            continue;
          }
          // expansion of each local variable into (global-list index, coefficient) pairs
          int expM[14][9];
          double expC[14][9];
          int expN[14];
          for (int a = 0; a < st.nloc; ++a) {
            expN[a] = 0;
            switch (st.type[a]) {
              case 0:
                expM[a][0] = st.m[a];
                expC[a][0] = 1.0;
                expN[a] = 1;
                break;
              case 1: {
                const auto& J = jm[st.end[a]].J;
                for (int d = 0; d < 9; ++d) {
                  const double c = J(st.k[a], d);
                  if (c == 0.0) continue;
                  expM[a][expN[a]] = st.m[a] + d;
                  expC[a][expN[a]++] = c;
                }
                gEnd[st.end[a]][st.k[a]] += gl[a];
                break;
              }
              case 2:
                for (int q = 0; q < st.k[a]; ++q) {
                  expM[a][expN[a]] = st.rlM[st.m[a] + q];
                  expC[a][expN[a]++] = st.rlC[st.m[a] + q];
                }
                break;
              default: break;
            }
          }
          const int M = int(st.globals.size());
          for (int a = 0; a < st.nloc; ++a)
            for (int q = 0; q < expN[a]; ++q) addG(st.gidx[expM[a][q]], expC[a][q] * gl[a]);
          if (wantH) {
            for (int a = 0; a < st.nloc; ++a)
              for (int b = 0; b < st.nloc; ++b) {
                const double hab = H(a, b);
                if (hab == 0.0) continue;
                for (int qa = 0; qa < expN[a]; ++qa) {
                  const double ca = expC[a][qa] * hab;
                  const int* row = &st.slots[expM[a][qa] * M];
                  for (int qb = 0; qb < expN[b]; ++qb) addH(row[expM[b][qb]], ca * expC[b][qb]);
                }
              }
          }
        }
        // the end-block stencils' driven gradient, mapped once per end: g_q = J^T g_driven (gEnd
        // also holds the other joint-driven stencils' part, which they expanded themselves)
        for (int e = 0; e < 2; ++e) {
          if (sg.end[e].crossing < 0 || !endGradDone[e]) continue;
          const Eigen::Matrix<double, 9, 1> gq = jm[e].J.transpose() * gEndB[e];
          for (int d = 0; d < 9; ++d) addG(as.jointGidx[s][e][d], gq[d]);
        }
        if (wantH)
          for (int e = 0; e < 2; ++e) {
            if (sg.end[e].crossing < 0) continue;
            const auto& Jm = jm[e].J;
            Eigen::Matrix<double, 9, 9> Hj = Jm.transpose() * Hdd[e] * Jm;
            // the map's second derivatives are non-zero only among (omega, alpha, len_X)
            const int nz[5] = {3, 4, 5, 6, 7 + sg.end[e].label};
            for (int k = 0; k < 7; ++k) {
              const double gk = gEnd[e][k];
              const auto& Hk = jm[e].H[k];
              for (int a : nz)
                for (int b : nz) Hj(a, b) += gk * Hk(a, b);
            }
            const auto& js = as.jointSlots[s][e];
            for (int a = 0; a < 9; ++a)
              for (int b = a; b < 9; ++b) addH(js[a * 9 + b], Hj(a, b));
            const int nf = int(as.endFree[s][e].size());
            if (nf == 0) continue;
            const Eigen::Matrix<double, 9, Eigen::Dynamic, 0, 9, 32> Gf = Jm.transpose() * Hdf[e];
            const int* es = as.endSlots[s][e].data();
            for (int d = 0; d < 9; ++d)
              for (int f = 0; f < nf; ++f) addH(es[d * nf + f], Gf(d, f));
          }
      }
    });
  });
  // shared entries, in segment order (deterministic)
  for (int s = 0; s < S; ++s) {
    for (size_t k = 0; k < as.sharedGrad[s].size(); ++k) gp[as.sharedGrad[s][k]] += as.privG[s][k];
    if (wantH)
      for (size_t k = 0; k < as.sharedSlots[s].size(); ++k) h[as.sharedSlots[s][k]] += as.privH[s][k];
  }
  // attraction
  if (m_att.weight != 0) {
    const double sc = m_att.weight / (m_l0 * m_l0);
    for (int c = 0; c < numCrossings(); ++c) {
      const int o = crossingDofOffset(c);
      const double w = sc * m_joints[c].weight;
      g.segment<3>(o) += w * (m_x.segment<3>(o) - m_joints[c].target);
      if (wantH)
        for (int d = 0; d < 3; ++d) h[as.diagSlot[o + d]] += w;
    }
    if (m_surface && m_sampleWeight > 0) {
      const double w = sc * m_sampleWeight;
      for (size_t i = 0; i < m_samples.size(); ++i) {
        const int d = m_segs[m_samples[i].first].vdof[m_samples[i].second];
        g.segment<3>(d) += w * (m_segs[m_samples[i].first].pos[m_samples[i].second] - m_closest[i]);
        if (!wantH) continue;
        Eigen::Matrix3d Hs = w * Eigen::Matrix3d::Identity();
        if (!m_att.holdClosestPointsFixed) {
          const auto& ci = m_closestInfo[i];
          const Eigen::Vector3d u = ci.second;
          if (ci.first == 2) Hs = w * u * u.transpose();
          else if (ci.first == 1) Hs = w * (Eigen::Matrix3d::Identity() - u * u.transpose());
        }
        int k = 0;
        for (int a = 0; a < 3; ++a)
          for (int b = a; b < 3; ++b) h[as.sampleSlots[i][k++]] += Hs(a, b);
      }
    }
  }
  if (gOut) *gOut = std::move(g);
}

void WeaveModel::gradient(Eigen::VectorXd& gx, Eigen::VectorXd* gp) const {
  if (!gp) {
    assemble(false, &gx, nullptr);
    return;
  }
  Eigen::VectorXd g;
  assemble(true, &g, nullptr);
  gx = g.head(m_nx);
  *gp = g.tail(m_np);
}
Eigen::VectorXd WeaveModel::gradientX() const {
  Eigen::VectorXd g;
  gradient(g);
  return g;
}
Eigen::VectorXd WeaveModel::gradientP() const {
  Eigen::VectorXd gx, gp;
  gradient(gx, &gp);
  return gp;
}
void WeaveModel::hessianXX(Eigen::SparseMatrix<double>& H) const { assemble(false, nullptr, &H); }
void WeaveModel::derivativesXX(Eigen::VectorXd& g, Eigen::SparseMatrix<double>& H) const {
  assemble(false, &g, &H);
}
void WeaveModel::hessianFull(Eigen::SparseMatrix<double>& H) const { assemble(true, nullptr, &H); }
void WeaveModel::hessian(HessianBlocks& blocks) const {
  Eigen::SparseMatrix<double> H;
  assemble(true, nullptr, &H);
  std::vector<Eigen::Triplet<double>> txx, txp, tpp;
  for (int c = 0; c < H.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(H, c); it; ++it) {
      const int r = int(it.row());
      if (c < m_nx) txx.emplace_back(r, c, it.value());
      else if (r < m_nx) txp.emplace_back(r, c - m_nx, it.value());
      else tpp.emplace_back(r - m_nx, c - m_nx, it.value());
    }
  blocks.xx.resize(m_nx, m_nx);
  blocks.xx.setFromTriplets(txx.begin(), txx.end());
  blocks.xp.resize(m_nx, m_np);
  blocks.xp.setFromTriplets(txp.begin(), txp.end());
  blocks.pp.resize(m_np, m_np);
  blocks.pp.setFromTriplets(tpp.begin(), tpp.end());
}

Eigen::VectorXd WeaveModel::lumpedMassDiagonal() const {
  const int n = m_n;
  Eigen::VectorXd M = Eigen::VectorXd::Zero(m_nx);
  for (int s = 0; s < numSegments(); ++s) {
    const Segment& sg = m_segs[s];
    std::vector<double> mv(n + 1, 0.0), mt(n, 0.0);
    for (int j = 0; j < n; ++j) {
      const double l = std::abs(sg.restLen[j]);
      mv[j] += 0.5 * sg.stiff[j].area * l;
      mv[j + 1] += 0.5 * sg.stiff[j].area * l;
      mt[j] = l * sg.stiff[j].inertiaSum;
    }
    for (int v = 0; v <= n; ++v)
      if (sg.vdof[v] >= 0) M.segment<3>(sg.vdof[v]).array() += mv[v];
    for (int j = 0; j < n; ++j)
      if (sg.tdof[j] >= 0) M[sg.tdof[j]] += mt[j];
    for (int e = 0; e < 2; ++e) {
      if (sg.end[e].crossing < 0) continue;
      const JointMapDerivs d = jointMap(s, e);
      const int o = crossingDofOffset(sg.end[e].crossing);
      const int a = sg.end[e].edge;
      const double m7[7] = {mv[a], mv[a], mv[a], mv[a + 1], mv[a + 1], mv[a + 1], mt[a]};
      for (int c = 0; c < 9; ++c)
        for (int k = 0; k < 7; ++k) M[o + c] += d.J(k, c) * d.J(k, c) * m7[k];
    }
  }
  const double mx = M.maxCoeff();
  for (int i = 0; i < m_nx; ++i)
    if (!(M[i] > 1e-12 * mx)) M[i] = 1e-12 * mx + 1e-300;
  return M;
}

// ---------------------------------------------------------------------------------------------
std::vector<double> WeaveModel::sourceFrames() const {
  std::vector<double> out;
  auto put = [&](const Eigen::Vector3d& v) { out.insert(out.end(), {v.x(), v.y(), v.z()}); };
  for (const auto& sg : m_segs) {
    for (int j = 0; j < m_n; ++j) { put(sg.srcT[j]); put(sg.srcR[j]); }
    for (int i = 0; i <= m_n; ++i) out.push_back(sg.srcTwist[i]);
    for (const auto& se : sg.end) out.push_back(se.sourceTheta);
  }
  for (const auto& jt : m_joints) { put(jt.bs); put(jt.ns); }
  return out;
}

void WeaveModel::setSourceFrames(const std::vector<double>& f) {
  const size_t need = m_segs.size() * size_t(6 * m_n + (m_n + 1) + 2) + 6 * m_joints.size();
  if (f.size() != need) throw std::invalid_argument("setSourceFrames: wrong size");
  size_t k = 0;
  auto get = [&]() { Eigen::Vector3d v(f[k], f[k + 1], f[k + 2]); k += 3; return v; };
  for (auto& sg : m_segs) {
    for (int j = 0; j < m_n; ++j) { sg.srcT[j] = get(); sg.srcR[j] = get(); }
    for (int i = 0; i <= m_n; ++i) sg.srcTwist[i] = f[k++];
    for (auto& se : sg.end) se.sourceTheta = f[k++];
  }
  for (auto& jt : m_joints) { jt.bs = get(); jt.ns = get(); }
  setDoFs(m_x);
}

std::vector<Eigen::Vector3d> WeaveModel::segmentNormals(int s) const {
  const Segment& sg = m_segs[s];
  std::vector<Eigen::Vector3d> out(m_n);
  for (int j = 0; j < m_n; ++j) {
    const Eigen::Vector3d t = (sg.pos[j + 1] - sg.pos[j]).normalized();
    const Eigen::Vector3d r1 = parallelTransport(sg.srcT[j], t, sg.srcR[j]);
    const Eigen::Vector3d r2 = t.cross(r1);
    out[j] = (-std::sin(sg.theta[j]) * r1 + std::cos(sg.theta[j]) * r2).normalized();
  }
  return out;
}

std::vector<double> WeaveModel::segmentRestKappas(int s) const {
  return std::vector<double>(m_segs[s].restKappa.begin() + 1, m_segs[s].restKappa.end() - 1);
}

std::vector<DesignRibbon> WeaveModel::extractRibbons() const {
  const int n = m_n;
  const auto& segs = m_network.segments();
  const auto& crs = m_network.crossings();
  std::vector<DesignRibbon> out;
  int id = 0;
  for (const auto& rb : m_network.ribbons()) {
    DesignRibbon d;
    d.id = id;
    d.label = "R" + std::to_string(id + 1);
    ++id;
    d.closed = rb.closed;
    d.segments = rb.segments;
    double arc = 0;
    auto addEdge = [&](int s, int j, double angle) {
      const Segment& sg = m_segs[s];
      d.restLengths.push_back(sg.restLen[j]);
      d.turningAngles.push_back(angle);
      d.widths.push_back(sg.width[j]);
      d.points.push_back(sg.pos[j]);
      d.normals.push_back(segmentNormals(s)[j]);
      // a crossing at this edge's midpoint?
      for (int e = 0; e < 2; ++e)
        if (sg.end[e].crossing >= 0 && sg.end[e].edge == j) {
          RibbonCrossingRef ref;
          ref.crossing = sg.end[e].crossing;
          ref.edge = int(d.restLengths.size()) - 1;
          ref.arclength = arc + 0.5 * sg.restLen[j];
          ref.over = crs[ref.crossing].offsetSign(sg.end[e].label) > 0;
          d.crossings.push_back(ref);
        }
      arc += sg.restLen[j];
    };
    for (size_t q = 0; q < rb.segments.size(); ++q) {
      const int s = rb.segments[q];
      const Segment& sg = m_segs[s];
      // edge 0 is the previous segment's last edge when the ribbon continues through a crossing
      const bool shared0 = q > 0 || (rb.closed && sg.end[0].crossing >= 0);
      if (!shared0) addEdge(s, 0, 0.0);
      for (int j = 1; j < n; ++j) addEdge(s, j, 2.0 * std::atan(0.5 * sg.restKappa[j]));
    }
    if (!rb.closed && !rb.segments.empty()) d.points.push_back(m_segs[rb.segments.back()].pos[n]);
    (void)segs;
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace weft::sim

namespace weft::sim {

void applyDensityBasedWidths(WeaveModel& model, double s0, double s1) {
  const auto& net = model.network();
  const auto& segs = net.segments();
  const int C = int(net.crossings().size());
  const int n = model.resolution();
  std::vector<double> r(C, 0.0), cnt(C, 0.0);
  std::vector<std::vector<int>> nbr(C);
  for (size_t s = 0; s < segs.size(); ++s) {
    const double L = model.getDesign()[model.restLengthIndex(int(s))];
    const int a = segs[s].startCrossing, b = segs[s].endCrossing;
    for (int c : {a, b})
      if (c >= 0) {
        r[c] += L;
        cnt[c] += 1;
      }
    if (a >= 0 && b >= 0) {
      nbr[a].push_back(b);
      nbr[b].push_back(a);
    }
  }
  for (int c = 0; c < C; ++c) r[c] = cnt[c] > 0 ? r[c] / cnt[c] : 0.0;
  for (int it = 0; it < 10; ++it) {
    std::vector<double> q = r;
    for (int c = 0; c < C; ++c) {
      if (nbr[c].empty()) continue;
      double m = 0;
      for (int o : nbr[c]) m += r[o];
      q[c] = 0.75 * r[c] + 0.25 * m / double(nbr[c].size());
    }
    r = q;
  }
  const double lo = C ? *std::min_element(r.begin(), r.end()) : 0.0;
  const double hi = C ? *std::max_element(r.begin(), r.end()) : 1.0;
  auto scaleAt = [&](int c) {
    const double t = hi > lo ? (r[c] - lo) / (hi - lo) : 0.5;
    return s0 + (s1 - s0) * t;
  };
  const double w = model.material().width;
  for (size_t s = 0; s < segs.size(); ++s) {
    const int a = segs[s].startCrossing, b = segs[s].endCrossing;
    const double sa = a >= 0 ? scaleAt(a) : (b >= 0 ? scaleAt(b) : 1.0);
    const double sb = b >= 0 ? scaleAt(b) : sa;
    std::vector<double> widths(n);
    for (int j = 0; j < n; ++j) {
      // edge midpoint parameter between the two crossing centres (edge 0 and n-1 are on them)
      const double t = std::clamp(double(j) / double(n - 1), 0.0, 1.0);
      widths[j] = w * (sa + (sb - sa) * t);
    }
    model.setEdgeWidths(int(s), widths);
  }
}

void WeaveModel::setCrossingType(int crossing, CrossingType type) {
  if (crossing < 0 || crossing >= numCrossings()) throw std::invalid_argument("setCrossingType: no such crossing");
  m_network.crossings()[crossing].type = type;
  const Crossing& c = m_network.crossings()[crossing];
  for (auto& sg : m_segs)
    for (auto& se : sg.end)
      if (se.crossing == crossing) se.offset = c.offsetSign(se.label) * 0.5 * m_material.thickness;
  setDoFs(m_x);
}

}  // namespace weft::sim
