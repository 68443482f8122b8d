// WeaveModel: state, indexing, joint-map derivatives, energies, source frames and crossing forces.
// The rest lives beside it: weave_model_build.cpp (initial state), weave_assembly_plan.cpp and
// weave_assembler.cpp (sparsity pattern and generic stencil assembler), weave_attraction.cpp
// (target term), weave_export.cpp (ribbons, density widths), crossing_force_derivs.cpp (stage-III
// derivatives); joint_map.hpp holds the joint map as pure functions. Derivations: docs/sim.md.
// Conventions: weave_model.hpp.
#include "weft/sim/weave_model.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "sim/dual2.hpp"
#include "sim/joint_map.hpp"
#include "sim/weave_assembly.hpp"
#include "sim/weave_parallel.hpp"

namespace weft::sim {

using jointmap::JointEndConst;
using jointmap::jointMapFrame;
using jointmap::jointMapT;
using jointmap::rotate;
using parallel::forEachSegmentOn;
using parallel::reduceSegments;
using parallel::runParallel;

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

double WeaveModel::energy() const { return elasticEnergy() + attractionEnergy(); }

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
