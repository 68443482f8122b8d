// Per-stencil discrete elastic rod energies with exact gradients and Hessians.
//
// The vertex stencil is differentiated in stages, all in closed form (docs/sim.md §2.1):
//   1. the theta-free geometry (P0, Q0, P1, Q1, psi) as rational functions of seven scalar products
//      sigma of the tangents and transported directors (SigmaDerivs, EdgeFrameDerivs), then the five
//      quantities q = (kappa^0_0, kappa^0_1, kappa^1_0, kappa^1_1, m) in (sigma, theta_{i-1}, theta_i);
//   2. the quadratic form F(q, lbar_{i-1}, lbar_i, kappaBar) (vertexFormDerivs);
//   3. chain rule F o q o sigma, then t = e/|e| (normalisation derivatives), then e = x' - x.
// vertexEnergyAutoDiff computes the same with second-order forward AD (Dual2) of stage 1: the
// test oracle of the closed form (tests/core/test_sim_rod.cpp).
#include "weft/sim/rod_stencils.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "sim/dual2.hpp"

namespace weft::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

template <class T>
void vertexQuantities(const V3<T>& t0, const V3<T>& t1, const T& th0, const T& th1,
                      const VertexFrames& fr, T q[5]) {
  using std::atan2;
  using std::cos;
  using std::sin;
  const V3<double> ts0(fr.ts0), rs0(fr.rs0), ts1(fr.ts1), rs1(fr.rs1);
  const auto r10 = parallelTransport(ts0, t0, rs0);
  const auto r20 = cross(t0, r10);
  const auto r11 = parallelTransport(ts1, t1, rs1);
  const auto r21 = cross(t1, r11);
  const T c0 = cos(th0), s0 = sin(th0), c1 = cos(th1), s1 = sin(th1);
  const auto kbs = cross(t0, t1);
  const T f = 2.0 / (1.0 + dot(t0, t1));
  // d1 = c r1 + s r2, d2 = -s r1 + c r2
  const T kr10 = dot(kbs, r10), kr20 = dot(kbs, r20), kr11 = dot(kbs, r11), kr21 = dot(kbs, r21);
  q[0] = f * (kr20 * c0 - kr10 * s0);
  q[1] = -(f * (kr10 * c0 + kr20 * s0));
  q[2] = f * (kr21 * c1 - kr11 * s1);
  q[3] = -(f * (kr11 * c1 + kr21 * s1));
  const auto u = parallelTransport(t0, t1, r10);
  T ang = atan2(dot(cross(u, r11), t1), dot(u, r11));
  const double k = std::round((fr.sourceTwist - value(ang)) / (2 * kPi));
  ang = ang + 2 * kPi * k;
  q[4] = th1 - th0 + ang;
}

// Theta-free part of the vertex quantities: with f = 2/(1 + t0.t1), kb = f t0 x t1,
// P_j = kb . r1_j, Q_j = kb . r2_j, and the reference twist psi, one has
// kappa^j = (Q_j cos th_j - P_j sin th_j, -(P_j cos th_j + Q_j sin th_j)), m = th1 - th0 + psi.
// Takes the transported frames r1_j = PT(ts_j -> t_j) rs_j, r2_j = t_j x r1_j from the caller (each
// depends on one tangent only, so the caller differentiates them in 3 variables and lifts them).
template <class T>
void vertexGeometryFromFrames(const V3<T>& t0, const V3<T>& t1, const V3<T>& r10, const V3<T>& r20,
                              const V3<T>& r11, const V3<T>& r21, const VertexFrames& fr, T out[5]) {
  using std::atan2;
  const auto kbs = cross(t0, t1);
  const T c = dot(t0, t1);
  const T opc = 1.0 + c;
  const T f = 2.0 / opc;
  const T p0 = dot(kbs, r10);
  out[0] = f * p0;
  out[1] = f * dot(kbs, r20);
  out[2] = f * dot(kbs, r11);
  out[3] = f * dot(kbs, r21);
  // u = PT(t0 -> t1) r10 = c r10 + kbs x r10 + (kbs . r10 / (1 + c)) kbs (parallelTransport, sharing
  // t0 x t1, t0 . t1 and kbs . r10 with the curvature terms)
  const auto u = scale(r10, c) + cross(kbs, r10) + scale(kbs, p0 / opc);
  // (u x r11) . t1 = -u . (t1 x r11) = -u . r21 (triple product)
  T ang = atan2(-dot(u, r21), dot(u, r11));
  const double k = std::round((fr.sourceTwist - value(ang)) / (2 * kPi));
  out[4] = ang + 2 * kPi * k;
}

template <class T>
T vertexForm(const T q[5], const T& lb0, const T& lb1, const T& kbar, const VertexStiffness& k) {
  const T L = lb0 + lb1;
  const T iL2 = 1.0 / (L * L);
  const T a = q[0] - kbar, b = q[2] - kbar;
  T e = lb0 * iL2 * (k.B1 * (a * a) + k.B2 * (q[1] * q[1])) +
        lb1 * iL2 * (k.B1 * (b * b) + k.B2 * (q[3] * q[3]));
  if (k.beta != 0) e = e + k.beta * (q[4] * q[4]) / L;
  return e;
}

// vertexForm with its exact gradient and Hessian in w = [q0..q4, lb0, lb1, kbar] (closed form of
// the small rational function; replaces forward AD in the assembly).
double vertexFormDerivs(const double q[5], double lb0, double lb1, double kbar, const VertexStiffness& k,
                        Eigen::Matrix<double, 8, 1>& g, Eigen::Matrix<double, 8, 8>& H) {
  const double L = lb0 + lb1, iL = 1.0 / L, iL2 = iL * iL, iL3 = iL2 * iL, iL4 = iL2 * iL2;
  const double a = q[0] - kbar, b = q[2] - kbar;
  const double A0 = k.B1 * a * a + k.B2 * q[1] * q[1], A1 = k.B1 * b * b + k.B2 * q[3] * q[3];
  const double W = lb0 * A0 + lb1 * A1;
  const double tq = k.beta * q[4] * q[4];
  const double E = W * iL2 + tq * iL;
  // d/dq of the per-edge terms before the lb_j / L^2 weight
  const double X0 = 2 * k.B1 * a, X1 = 2 * k.B2 * q[1], X2 = 2 * k.B1 * b, X3 = 2 * k.B2 * q[3];
  const double w0 = lb0 * iL2, w1 = lb1 * iL2;
  g[0] = w0 * X0;
  g[1] = w0 * X1;
  g[2] = w1 * X2;
  g[3] = w1 * X3;
  g[4] = 2 * k.beta * q[4] * iL;
  g[5] = A0 * iL2 - 2 * W * iL3 - tq * iL2;
  g[6] = A1 * iL2 - 2 * W * iL3 - tq * iL2;
  g[7] = -(w0 * X0 + w1 * X2);
  H.setZero();
  H(0, 0) = 2 * k.B1 * w0;
  H(1, 1) = 2 * k.B2 * w0;
  H(2, 2) = 2 * k.B1 * w1;
  H(3, 3) = 2 * k.B2 * w1;
  H(4, 4) = 2 * k.beta * iL;
  H(0, 7) = -2 * k.B1 * w0;
  H(2, 7) = -2 * k.B1 * w1;
  H(7, 7) = 2 * k.B1 * (w0 + w1);
  // d w_j / d lb_j = 1/L^2 - 2 lb_j/L^3, d w_j / d lb_other = -2 lb_j / L^3
  const double dw0_0 = iL2 - 2 * lb0 * iL3, dw0_1 = -2 * lb0 * iL3;
  const double dw1_1 = iL2 - 2 * lb1 * iL3, dw1_0 = -2 * lb1 * iL3;
  H(0, 5) = X0 * dw0_0;
  H(0, 6) = X0 * dw0_1;
  H(1, 5) = X1 * dw0_0;
  H(1, 6) = X1 * dw0_1;
  H(2, 5) = X2 * dw1_0;
  H(2, 6) = X2 * dw1_1;
  H(3, 5) = X3 * dw1_0;
  H(3, 6) = X3 * dw1_1;
  H(4, 5) = H(4, 6) = -2 * k.beta * q[4] * iL2;
  H(5, 7) = -(X0 * dw0_0 + X2 * dw1_0);
  H(6, 7) = -(X0 * dw0_1 + X2 * dw1_1);
  const double t2 = 2 * tq * iL3;
  H(5, 5) = -4 * A0 * iL3 + 6 * W * iL4 + t2;
  H(5, 6) = -2 * (A0 + A1) * iL3 + 6 * W * iL4 + t2;
  H(6, 6) = -4 * A1 * iL3 + 6 * W * iL4 + t2;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < i; ++j) H(i, j) = H(j, i);
  return E;
}

VertexStiffness selectTerms(const VertexStiffness& k, VertexTerms terms) {
  VertexStiffness s = k;
  if (terms == VertexTerms::Bend) s.beta = 0;
  if (terms == VertexTerms::Twist) s.B1 = s.B2 = 0;
  return s;
}

// Stages 3 and 4 of the vertex stencil: from derivatives in y = [t0, t1, th0, th1, lb0, lb1, kbar]
// (t_j treated as free 3-vectors) to the 14 local variables, through t_j = e_j / r_j and
// e0 = x1 - x0, e1 = x2 - x1. R = 5 keeps all of (th0, th1, lb0, lb1, kbar); R = 2 only the angles
// (the state-only derivatives: the design rows and columns of grad/hess are left as they are).
template <int R>
void finishVertexDerivs(const Eigen::Matrix<double, 11, 1>& gy, const Eigen::Matrix<double, 11, 11>& Hy,
                        const Eigen::Vector3d& t0, const Eigen::Vector3d& t1, double r0, double r1, Vec14& grad,
                        Mat14& hess) {
  // Stage 3: t_j = e_j / r_j, dt_j/de_j = P_j / r_j with P_j = I - t_j t_j^T (symmetric).
  // z = [e0, e1, th0, th1, lb0, lb1, kbar]
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Pr[2] = {(I3 - t0 * t0.transpose()) / r0, (I3 - t1 * t1.transpose()) / r1};
  Eigen::Matrix<double, 11, 1> gz = gy;
  Eigen::Matrix<double, 11, 11> Hz;
  for (int i = 0; i < 2; ++i) {
    gz.segment<3>(3 * i) = Pr[i] * gy.segment<3>(3 * i);
    const Eigen::Matrix<double, 3, R> HiR = Pr[i] * Hy.template block<3, R>(3 * i, 6);
    Hz.template block<3, R>(3 * i, 6) = HiR;
    Hz.template block<R, 3>(6, 3 * i) = HiR.transpose();
    for (int j = i; j < 2; ++j) {
      const Eigen::Matrix3d B = Pr[i] * Hy.block<3, 3>(3 * i, 3 * j) * Pr[j];
      Hz.block<3, 3>(3 * i, 3 * j) = B;
      if (j != i) Hz.block<3, 3>(3 * j, 3 * i) = B.transpose();
    }
  }
  Hz.template block<R, R>(6, 6) = Hy.template block<R, R>(6, 6);
  for (int j = 0; j < 2; ++j) {
    const Eigen::Vector3d g = gy.segment<3>(3 * j);
    const Eigen::Vector3d t = j == 0 ? t0 : t1;
    const double r = j == 0 ? r0 : r1;
    const double gt = g.dot(t);
    const Eigen::Matrix3d S =
        (3 * gt * t * t.transpose() - g * t.transpose() - t * g.transpose() - gt * I3) / (r * r);
    Hz.block<3, 3>(3 * j, 3 * j) += S;
  }
  // Stage 4: e0 = x1 - x0, e1 = x2 - x1 (x0 -> -e0, x1 -> e0 - e1, x2 -> e1)
  grad.segment<3>(0) = -gz.segment<3>(0);
  grad.segment<3>(3) = gz.segment<3>(0) - gz.segment<3>(3);
  grad.segment<3>(6) = gz.segment<3>(3);
  grad.template segment<R>(9) = gz.template segment<R>(6);
  const Eigen::Matrix3d E00 = Hz.block<3, 3>(0, 0), E01 = Hz.block<3, 3>(0, 3), E11 = Hz.block<3, 3>(3, 3);
  const Eigen::Matrix<double, 3, R> Z0 = Hz.template block<3, R>(0, 6), Z1 = Hz.template block<3, R>(3, 6);
  hess.block<3, 3>(0, 0) = E00;
  hess.block<3, 3>(0, 3) = E01 - E00;
  hess.block<3, 3>(0, 6) = -E01;
  hess.block<3, 3>(3, 3) = E00 - E01 - E01.transpose() + E11;
  hess.block<3, 3>(3, 6) = E01 - E11;
  hess.block<3, 3>(6, 6) = E11;
  hess.block<3, 3>(3, 0) = hess.block<3, 3>(0, 3).transpose();
  hess.block<3, 3>(6, 0) = hess.block<3, 3>(0, 6).transpose();
  hess.block<3, 3>(6, 3) = hess.block<3, 3>(3, 6).transpose();
  hess.template block<3, R>(0, 9) = -Z0;
  hess.template block<3, R>(3, 9) = Z0 - Z1;
  hess.template block<3, R>(6, 9) = Z1;
  hess.template block<R, 9>(9, 0) = hess.template block<9, R>(0, 9).transpose();
  hess.template block<R, R>(9, 9) = Hz.template block<R, R>(6, 6);
}

// --- closed-form derivatives of the vertex stencil (see docs/sim.md §2.1) ---

// Cross-product matrix: cross3(v) * u = v x u.
inline Eigen::Matrix3d cross3(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Transported director r1(t) = PT(s -> t) r of one edge as a function of its tangent t (a free
// 3-vector), with r2 = t x r1. Expanding the transport,
//   r1 = (s.t) r - (r.t) s + (s.r) t + phi (s x t),   phi = -(m.t) / (1 + s.t),  m = s x r,
// so dr1/dt = r s^T - s r^T + (s.r) I + (s x t) grad(phi)^T + phi [s]x and, for any vector lam,
//   sum_i lam_i d2 r1_i/dt2 = (lam.(s x t)) Hess(phi) + w grad(phi)^T + grad(phi) w^T,  w = lam x s.
struct EdgeFrameDerivs {
  Eigen::Vector3d r1, r2, sxt, s, gphi;
  Eigen::Matrix3d J1, J2, Hphi;
  void compute(const Eigen::Vector3d& src, const Eigen::Vector3d& dir, const Eigen::Vector3d& t) {
    s = src;
    const double c = s.dot(t), d = 1.0 + c, id = 1.0 / d;
    const Eigen::Vector3d m = s.cross(dir);
    const double mt = m.dot(t), sr = s.dot(dir);
    const double phi = -mt * id;
    sxt = s.cross(t);
    r1 = c * dir - dir.dot(t) * s + sr * t + phi * sxt;
    r2 = t.cross(r1);
    gphi = -id * m + (mt * id * id) * s;
    Hphi = (id * id) * (m * s.transpose() + s * m.transpose()) - (2 * mt * id * id * id) * (s * s.transpose());
    J1 = dir * s.transpose() - s * dir.transpose() + sxt * gphi.transpose() + phi * cross3(s);
    J1.diagonal().array() += sr;
    J2 = cross3(t) * J1 - cross3(r1);
  }
  // sum_i lam_i d2 r1_i / dt dt
  Eigen::Matrix3d contract(const Eigen::Vector3d& lam) const {
    const Eigen::Vector3d w = lam.cross(s);
    const Eigen::Matrix3d wg = w * gphi.transpose();
    return lam.dot(sxt) * Hphi + wg + wg.transpose();
  }
};

// Vertex-stencil geometry in closed form. With a = t_{i-1}, b = t_i and the transported frames
// (r1_0, r2_0)(a), (r1_1, r2_1)(b), every theta-free quantity is a rational function of seven scalars
//   sigma = (c, beta1, beta2, gamma1, gamma2, alpha00, alpha01)
//         = (a.b, b.r1_0, b.r2_0, a.r1_1, a.r2_1, r1_0.r1_1, r1_0.r2_1):
// with f = 2/(1+c), h = 1/(1+c) (using |a| = |b| = 1 and a.r1_0 = b.r1_1 = 0, i.e. a different but
// equal-on-the-unit-spheres extension of the same function, which is all the normalisation t = e/|e|
// sees),
//   P0 = kb.r1_0 = -f beta2,  Q0 = kb.r2_0 = f beta1,  P1 = f gamma2,  Q1 = -f gamma1,
//   psi = atan2(-Y, X),  X = u.r1_1 = c alpha00 - beta1 gamma1 - h beta2 gamma2,
//                        Y = u.r2_1 = c alpha01 - beta1 gamma2 + h beta2 gamma1,
// u = PT(a -> b) r1_0. The chain is E <- q(sigma, theta) <- sigma(a, b); sigma's first derivatives and
// the contraction sum_m w_m d2 sigma_m / d(a,b)^2 are formed from the edge frames' derivatives above.
struct SigmaDerivs {
  double v[7];
  Eigen::Matrix<double, 7, 6> J;
  EdgeFrameDerivs F0, F1;
  Eigen::Vector3d a, b;
  void compute(const Eigen::Vector3d& t0, const Eigen::Vector3d& t1, const VertexFrames& fr) {
    a = t0;
    b = t1;
    F0.compute(fr.ts0, fr.rs0, a);
    F1.compute(fr.ts1, fr.rs1, b);
    v[0] = a.dot(b);
    v[1] = b.dot(F0.r1);
    v[2] = b.dot(F0.r2);
    v[3] = a.dot(F1.r1);
    v[4] = a.dot(F1.r2);
    v[5] = F0.r1.dot(F1.r1);
    v[6] = F0.r1.dot(F1.r2);
    J.row(0) << b.transpose(), a.transpose();
    J.row(1) << (F0.J1.transpose() * b).transpose(), F0.r1.transpose();
    J.row(2) << (F0.J2.transpose() * b).transpose(), F0.r2.transpose();
    J.row(3) << F1.r1.transpose(), (F1.J1.transpose() * a).transpose();
    J.row(4) << F1.r2.transpose(), (F1.J2.transpose() * a).transpose();
    J.row(5) << (F0.J1.transpose() * F1.r1).transpose(), (F1.J1.transpose() * F0.r1).transpose();
    J.row(6) << (F0.J1.transpose() * F1.r2).transpose(), (F1.J2.transpose() * F0.r1).transpose();
  }
  // sum_m w_m d2 sigma_m / d(a, b)^2 (6 x 6). For a vector v, v.r2(t) = r1(t).(v x t), whose
  // Hessian is sum_i (v x t)_i d2 r1_i + J1^T [v]x + [v]x^T J1.
  Eigen::Matrix<double, 6, 6> contract(const double w[7]) const {
    Eigen::Matrix<double, 6, 6> H;
    const Eigen::Vector3d lam0 = w[1] * b + w[2] * b.cross(a) + w[5] * F1.r1 + w[6] * F1.r2;
    Eigen::Matrix3d Saa = F0.J1.transpose() * cross3(w[2] * b);
    H.topLeftCorner<3, 3>() = F0.contract(lam0) + Saa + Saa.transpose();
    const Eigen::Vector3d lam1 = w[3] * a + w[4] * a.cross(b) + w[5] * F0.r1 + w[6] * F0.r1.cross(b);
    Eigen::Matrix3d Sbb = F1.J1.transpose() * cross3(w[4] * a + w[6] * F0.r1);
    H.bottomRightCorner<3, 3>() = F1.contract(lam1) + Sbb + Sbb.transpose();
    Eigen::Matrix3d Hab = w[1] * F0.J1.transpose() + w[2] * F0.J2.transpose() + w[3] * F1.J1 + w[4] * F1.J2 +
                          F0.J1.transpose() * (w[5] * F1.J1 + w[6] * F1.J2);
    Hab.diagonal().array() += w[0];
    H.topRightCorner<3, 3>() = Hab;
    H.bottomLeftCorner<3, 3>() = Hab.transpose();
    return H;
  }
};

}  // namespace

double rectangleTorsionConstant(double width, double thickness) {
  const double a = std::max(width, thickness), b = std::min(width, thickness);
  if (b <= 0) return 0;
  double sum = 0;
  for (int n = 1; n < 200; n += 2) {
    const double term = std::tanh(n * kPi * a / (2 * b)) / std::pow(double(n), 5);
    sum += term;
    if (term < 1e-18 * sum) break;
  }
  return a * b * b * b / 3.0 * (1.0 - 192.0 / std::pow(kPi, 5) * (b / a) * sum);
}

RibbonStiffness ribbonStiffness(double E, double nu, double w, double t) {
  RibbonStiffness s;
  s.area = w * t;
  s.stretch = E * s.area;
  s.bendInPlane = E * t * w * w * w / 12.0;
  s.bendOutOfPlane = E * w * t * t * t / 12.0;
  s.twist = E / (2 * (1 + nu)) * rectangleTorsionConstant(w, t);
  s.inertiaSum = (t * w * w * w + w * t * t * t) / 12.0;
  return s;
}

Eigen::Vector3d parallelTransport(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& u) {
  if (1.0 + a.dot(b) < 1e-14) return u;  // antiparallel: undefined, identity (authors' guard)
  return sim::parallelTransport(V3<double>(a), V3<double>(b), V3<double>(u)).val();
}

Eigen::Vector3d transportedDirector(const Eigen::Vector3d& ts, const Eigen::Vector3d& rs,
                                    const Eigen::Vector3d& t) {
  return parallelTransport(ts, t, rs);
}

double referenceTwist(const Eigen::Vector3d& t0, const Eigen::Vector3d& t1, const VertexFrames& fr) {
  double q[5];
  vertexQuantities(V3<double>(t0), V3<double>(t1), 0.0, 0.0, fr, q);
  return q[4];
}

double stretchEnergy(const Vec7& v, double ks, double rho) {
  const double lb = v[6];
  if (!(lb > 0)) return std::numeric_limits<double>::infinity();
  const double l = (v.segment<3>(3) - v.segment<3>(0)).norm();
  const double d = l - lb;
  return 0.5 * rho * ks * d * d / lb;
}

double stretchEnergy(const Vec7& v, double ks, double rho, Vec7& grad, Mat7& hess) {
  grad.setZero();
  hess.setZero();
  const double lb = v[6];
  if (!(lb > 0)) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d e = v.segment<3>(3) - v.segment<3>(0);
  const double l = e.norm();
  const Eigen::Vector3d t = e / l;
  const double c = rho * ks;
  const double d = l - lb;
  const double E = 0.5 * c * d * d / lb;
  // derivatives in (e, lb): dE/dl = c d/lb; dE/dlb = -c d/lb - c d^2/(2 lb^2) = c/2 (1 - l^2/lb^2)
  const double El = c * d / lb;
  const double Eb = 0.5 * c * (1.0 - l * l / (lb * lb));
  const double Ell = c / lb, Elb = -c * l / (lb * lb), Ebb = c * l * l / (lb * lb * lb);
  const Eigen::Matrix3d Hee = Ell * t * t.transpose() + El / l * (Eigen::Matrix3d::Identity() - t * t.transpose());
  const Eigen::Vector3d Heb = Elb * t;
  const Eigen::Vector3d ge = El * t;
  grad.segment<3>(0) = -ge;
  grad.segment<3>(3) = ge;
  grad[6] = Eb;
  hess.block<3, 3>(0, 0) = Hee;
  hess.block<3, 3>(3, 3) = Hee;
  hess.block<3, 3>(0, 3) = -Hee;
  hess.block<3, 3>(3, 0) = -Hee;
  hess.block<3, 1>(0, 6) = -Heb;
  hess.block<3, 1>(3, 6) = Heb;
  hess.block<1, 3>(6, 0) = -Heb.transpose();
  hess.block<1, 3>(6, 3) = Heb.transpose();
  hess(6, 6) = Ebb;
  return E;
}

double vertexEnergy(const Vec14& v, const VertexFrames& fr, const VertexStiffness& kIn,
                    VertexTerms terms) {
  const VertexStiffness k = selectTerms(kIn, terms);
  if (!(v[11] > 0) || !(v[12] > 0)) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d e0 = v.segment<3>(3) - v.segment<3>(0), e1 = v.segment<3>(6) - v.segment<3>(3);
  double q[5];
  vertexQuantities(V3<double>(e0.normalized()), V3<double>(e1.normalized()), v[9], v[10], fr, q);
  return vertexForm(q, v[11], v[12], v[13], k);
}

namespace {
// The closed-form stencil derivatives; kDesign = false skips everything that only feeds the design
// rows and columns (lbar_{i-1}, lbar_i, kbar), which stay zero. The state-state block is computed
// by the same operations either way.
template <bool kDesign>
double vertexEnergyClosed(const Vec14& v, const VertexFrames& fr, const VertexStiffness& kIn, Vec14& grad,
                          Mat14& hess, VertexTerms terms) {
  const VertexStiffness k = selectTerms(kIn, terms);
  grad.setZero();
  hess.setZero();
  if (!(v[11] > 0) || !(v[12] > 0)) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d e0 = v.segment<3>(3) - v.segment<3>(0), e1 = v.segment<3>(6) - v.segment<3>(3);
  const double r0 = e0.norm(), r1 = e1.norm();
  const Eigen::Vector3d t0 = e0 / r0, t1 = e1 / r1;

  // Stage 1: sigma(a, b) and the theta-free geometry G(sigma) = (P0, Q0, P1, Q1, psi)
  SigmaDerivs sd;
  sd.compute(t0, t1, fr);
  const double c = sd.v[0], b1 = sd.v[1], b2 = sd.v[2], g1 = sd.v[3], g2 = sd.v[4], a00 = sd.v[5],
               a01 = sd.v[6];
  const double h = 1.0 / (1.0 + c), f = 2 * h, f1 = -2 * h * h, f2 = 4 * h * h * h, h1 = -h * h,
               h2 = 2 * h * h * h;
  using V7s = Eigen::Matrix<double, 7, 1>;
  const double P[2] = {-f * b2, f * g2}, Q[2] = {f * b1, -f * g1};
  V7s dP[2], dQ[2];
  for (int j = 0; j < 2; ++j) dP[j].setZero(), dQ[j].setZero();
  dP[0][0] = -f1 * b2;
  dP[0][2] = -f;
  dQ[0][0] = f1 * b1;
  dQ[0][1] = f;
  dP[1][0] = f1 * g2;
  dP[1][4] = f;
  dQ[1][0] = -f1 * g1;
  dQ[1][3] = -f;
  const double X = c * a00 - b1 * g1 - h * b2 * g2, Y = c * a01 - b1 * g2 + h * b2 * g1;
  V7s dX, dY;
  dX << a00 - b2 * g2 * h1, -g1, -h * g2, -b1, -h * b2, c, 0;
  dY << a01 + b2 * g1 * h1, -g2, h * g1, h * b2, -b1, 0, c;
  double psi = std::atan2(-Y, X);
  psi += 2 * kPi * std::round((fr.sourceTwist - psi) / (2 * kPi));
  const double rho = X * X + Y * Y, irho = 1.0 / rho, irho2 = irho * irho;
  const V7s dpsi = irho * (Y * dX - X * dY);

  // q = (kappa^0_0, kappa^0_1, kappa^1_0, kappa^1_1, m) in zeta = (sigma, th0, th1)
  double qv[5];
  Eigen::Matrix<double, 5, 9> Jq = Eigen::Matrix<double, 5, 9>::Zero();
  double cs[2], sn[2];
  for (int j = 0; j < 2; ++j) {
    cs[j] = std::cos(v[9 + j]);
    sn[j] = std::sin(v[9 + j]);
    const int ia = 2 * j, ib = 2 * j + 1;
    qv[ia] = Q[j] * cs[j] - P[j] * sn[j];
    qv[ib] = -(P[j] * cs[j] + Q[j] * sn[j]);
    Jq.block<1, 7>(ia, 0) = (cs[j] * dQ[j] - sn[j] * dP[j]).transpose();
    Jq.block<1, 7>(ib, 0) = (-(cs[j] * dP[j] + sn[j] * dQ[j])).transpose();
    Jq(ia, 7 + j) = qv[ib];
    Jq(ib, 7 + j) = -qv[ia];
  }
  qv[4] = v[10] - v[9] + psi;
  Jq.block<1, 7>(4, 0) = dpsi.transpose();
  Jq(4, 7) = -1;
  Jq(4, 8) = 1;

  // Stage 2: F(q, lb0, lb1, kbar); its q-q block is diagonal
  Eigen::Matrix<double, 8, 1> Fg;
  Eigen::Matrix<double, 8, 8> FH;
  const double Fv = vertexFormDerivs(qv, v[11], v[12], v[13], k, Fg, FH);
  const Eigen::Matrix<double, 9, 1> gzeta = Jq.transpose() * Fg.head<5>();
  Eigen::Matrix<double, 9, 9> Hz = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 3> Hzp = Eigen::Matrix<double, 9, 3>::Zero();
  for (int i = 0; i < 5; ++i) {
    // Hz += FH_ii Jq_i^T Jq_i, entry (a, b) += (FH_ii Jq_ia) Jq_ib: the same products and sums as
    // Eigen's outer product (which was not inlined: ~1200 instructions per stencil), by columns
    const double fi = FH(i, i);
    if (fi != 0) {
      const Eigen::Matrix<double, 9, 1> w = fi * Jq.row(i).transpose();
      for (int b = 0; b < 9; ++b) Hz.col(b) += w * Jq(i, b);
    }
    if (kDesign) Hzp.noalias() += Jq.row(i).transpose() * FH.block<1, 3>(i, 5);
  }
  // sum_i Fg_i d2 q_i / d zeta^2
  Eigen::Matrix<double, 7, 7> W = Eigen::Matrix<double, 7, 7>::Zero();
  {
    const double wQ0 = Fg[0] * cs[0] - Fg[1] * sn[0], wP0 = -Fg[0] * sn[0] - Fg[1] * cs[0];
    const double wQ1 = Fg[2] * cs[1] - Fg[3] * sn[1], wP1 = -Fg[2] * sn[1] - Fg[3] * cs[1];
    W(0, 0) = f2 * (-wP0 * b2 + wQ0 * b1 + wP1 * g2 - wQ1 * g1);
    W(0, 1) = wQ0 * f1;
    W(0, 2) = -wP0 * f1;
    W(0, 3) = -wQ1 * f1;
    W(0, 4) = wP1 * f1;
    const double w4 = Fg[4];
    if (w4 != 0) {
      // psi = atan2(-Y, X): d2 psi = (X d2(-Y) + Y d2X)/rho + 2XY/rho^2 (dY dY^T - dX dX^T)
      //                             + (Y^2 - X^2)/rho^2 (dX dY^T + dY dX^T) (with signs for y = -Y)
      const double ax = w4 * Y * irho, ay = -w4 * X * irho;  // coefficients of d2X and d2Y
      W(0, 0) += ax * (-b2 * g2 * h2) + ay * (b2 * g1 * h2);
      W(0, 2) += ax * (-g2 * h1) + ay * (g1 * h1);
      W(0, 4) += ax * (-b2 * h1);
      W(0, 3) += ay * (b2 * h1);
      W(0, 5) += ax;
      W(0, 6) += ay;
      W(1, 3) += -ax;
      W(2, 4) += -ax * h;
      W(1, 4) += -ay;
      W(2, 3) += ay * h;
      // upper triangle so far; symmetrise, then add the rank-2 part
      for (int i = 0; i < 7; ++i)
        for (int j = 0; j < i; ++j) W(i, j) = W(j, i);
      const double cyy = 2 * X * Y * irho2 * w4, cxy = -(Y * Y - X * X) * irho2 * w4;
      // W += cyy (dY dY^T - dX dX^T), then W += cxy (dX dY^T + dY dX^T), entry by entry with the
      // products of Eigen's outer products (same results, without their temporaries)
      for (int b = 0; b < 7; ++b) W.col(b) += cyy * (dY * dY[b] - dX * dX[b]);
      for (int b = 0; b < 7; ++b) W.col(b) += cxy * (dX * dY[b] + dY * dX[b]);
    } else {
      for (int i = 0; i < 7; ++i)
        for (int j = 0; j < i; ++j) W(i, j) = W(j, i);
    }
  }
  Hz.topLeftCorner<7, 7>() += W;
  for (int j = 0; j < 2; ++j) {
    const int ia = 2 * j, ib = 2 * j + 1;
    const Eigen::Matrix<double, 7, 1> col =
        Fg[ia] * Jq.block<1, 7>(ib, 0).transpose() - Fg[ib] * Jq.block<1, 7>(ia, 0).transpose();
    Hz.block<7, 1>(0, 7 + j) += col;
    Hz.block<1, 7>(7 + j, 0) += col.transpose();
    Hz(7 + j, 7 + j) += -Fg[ia] * qv[ia] - Fg[ib] * qv[ib];
  }

  // zeta -> y = [t0, t1, th0, th1, lb0, lb1, kbar]
  const Eigen::Matrix<double, 7, 6>& Js = sd.J;
  Eigen::Matrix<double, 11, 1> gy;
  gy.head<6>() = Js.transpose() * gzeta.head<7>();
  gy.segment<2>(6) = gzeta.tail<2>();
  gy.tail<3>() = Fg.tail<3>();
  Eigen::Matrix<double, 11, 11> Hy;
  double wsig[7];
  for (int m = 0; m < 7; ++m) wsig[m] = gzeta[m];
  const Eigen::Matrix<double, 6, 7> JtH = Js.transpose() * Hz.topLeftCorner<7, 7>();
  Hy.topLeftCorner<6, 6>() = JtH * Js + sd.contract(wsig);
  Hy.block<6, 2>(0, 6) = Js.transpose() * Hz.block<7, 2>(0, 7);
  Hy.block<2, 2>(6, 6) = Hz.block<2, 2>(7, 7);
  if (kDesign) {
    Hy.block<6, 3>(0, 8) = Js.transpose() * Hzp.topRows<7>();
    Hy.block<2, 3>(6, 8) = Hzp.bottomRows<2>();
    Hy.bottomRightCorner<3, 3>() = FH.bottomRightCorner<3, 3>();
  }
  Hy.block<2, 6>(6, 0) = Hy.block<6, 2>(0, 6).transpose();
  if (kDesign) {
    Hy.block<3, 8>(8, 0) = Hy.block<8, 3>(0, 8).transpose();
    finishVertexDerivs<5>(gy, Hy, t0, t1, r0, r1, grad, hess);
  } else {
    finishVertexDerivs<2>(gy, Hy, t0, t1, r0, r1, grad, hess);
  }
  return Fv;
}
}  // namespace

double vertexEnergy(const Vec14& v, const VertexFrames& fr, const VertexStiffness& k, Vec14& grad, Mat14& hess,
                    VertexTerms terms) {
  return vertexEnergyClosed<true>(v, fr, k, grad, hess, terms);
}

double vertexEnergyStateDerivs(const Vec14& v, const VertexFrames& fr, const VertexStiffness& k, Vec14& grad,
                               Mat14& hess, VertexTerms terms) {
  return vertexEnergyClosed<false>(v, fr, k, grad, hess, terms);
}

double vertexEnergyAutoDiff(const Vec14& v, const VertexFrames& fr, const VertexStiffness& kIn, Vec14& grad,
                            Mat14& hess, VertexTerms terms) {
  const VertexStiffness k = selectTerms(kIn, terms);
  grad.setZero();
  hess.setZero();
  if (!(v[11] > 0) || !(v[12] > 0)) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d e0 = v.segment<3>(3) - v.segment<3>(0), e1 = v.segment<3>(6) - v.segment<3>(3);
  const double r0 = e0.norm(), r1 = e1.norm();
  const Eigen::Vector3d t0 = e0 / r0, t1 = e1 / r1;

  // Stage 1: q(t0, t1, th0, th1), from the theta-free geometry G(t0, t1) = (P0, Q0, P1, Q1, psi)
  using D6 = Dual2<6>;
  V3<D6> T0(D6::variable(t0[0], 0), D6::variable(t0[1], 1), D6::variable(t0[2], 2));
  V3<D6> T1(D6::variable(t1[0], 3), D6::variable(t1[1], 4), D6::variable(t1[2], 5));
  D6 G[5];
  {
    // the transported directors depend on one tangent each: differentiate them in 3 variables
    using D3 = Dual2<3>;
    V3<D6> R1[2], R2[2];
    for (int j = 0; j < 2; ++j) {
      const Eigen::Vector3d& tj = j == 0 ? t0 : t1;
      const V3<D3> T(D3::variable(tj[0], 0), D3::variable(tj[1], 1), D3::variable(tj[2], 2));
      const auto r1 = parallelTransport(V3<double>(j == 0 ? fr.ts0 : fr.ts1), T, V3<double>(j == 0 ? fr.rs0 : fr.rs1));
      const auto r2 = cross(T, r1);
      R1[j] = V3<D6>(lift<6>(r1.x, 3 * j), lift<6>(r1.y, 3 * j), lift<6>(r1.z, 3 * j));
      R2[j] = V3<D6>(lift<6>(r2.x, 3 * j), lift<6>(r2.y, 3 * j), lift<6>(r2.z, 3 * j));
    }
    vertexGeometryFromFrames(T0, T1, R1[0], R2[0], R1[1], R2[1], fr, G);
  }
  Eigen::Matrix<double, 5, 8> Jq = Eigen::Matrix<double, 5, 8>::Zero();
  Eigen::Matrix<double, 8, 8> Hq[5];
  for (auto& h : Hq) h.setZero();
  double qv[5];
  auto grad6 = [](const D6& d) {
    Eigen::Matrix<double, 6, 1> g;
    for (int a = 0; a < 6; ++a) g[a] = d.g[a];
    return g;
  };
  auto hess6 = [](const D6& d) {
    Eigen::Matrix<double, 6, 6> h;
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 6; ++b) h(a, b) = d.hess(a, b);
    return h;
  };
  for (int j = 0; j < 2; ++j) {
    const D6& P = G[2 * j];
    const D6& Q = G[2 * j + 1];
    const double th = v[9 + j], c = std::cos(th), sn = std::sin(th);
    const int ia = 2 * j, ib = 2 * j + 1, it = 6 + j;
    qv[ia] = Q.v * c - P.v * sn;
    qv[ib] = -(P.v * c + Q.v * sn);
    const Eigen::Matrix<double, 6, 1> gP = grad6(P), gQ = grad6(Q);
    const Eigen::Matrix<double, 6, 6> HP = hess6(P), HQ = hess6(Q);
    const Eigen::Matrix<double, 6, 1> ga = c * gQ - sn * gP, gb = -(c * gP + sn * gQ);
    Jq.block<1, 6>(ia, 0) = ga.transpose();
    Jq.block<1, 6>(ib, 0) = gb.transpose();
    Jq(ia, it) = qv[ib];
    Jq(ib, it) = -qv[ia];
    Hq[ia].topLeftCorner<6, 6>() = c * HQ - sn * HP;
    Hq[ib].topLeftCorner<6, 6>() = -(c * HP + sn * HQ);
    Hq[ia].block<6, 1>(0, it) = gb;
    Hq[ia].block<1, 6>(it, 0) = gb.transpose();
    Hq[ib].block<6, 1>(0, it) = -ga;
    Hq[ib].block<1, 6>(it, 0) = -ga.transpose();
    Hq[ia](it, it) = -qv[ia];
    Hq[ib](it, it) = -qv[ib];
  }
  qv[4] = v[10] - v[9] + G[4].v;
  Jq.block<1, 6>(4, 0) = grad6(G[4]).transpose();
  Jq(4, 6) = -1;
  Jq(4, 7) = 1;
  Hq[4].topLeftCorner<6, 6>() = hess6(G[4]);
  // Stage 2: F(q, lb0, lb1, kbar)
  Eigen::Matrix<double, 8, 1> Fg;
  Eigen::Matrix<double, 8, 8> FH;
  const double Fv = vertexFormDerivs(qv, v[11], v[12], v[13], k, Fg, FH);
  // y = [t0, t1, th0, th1, lb0, lb1, kbar]
  Eigen::Matrix<double, 11, 1> gy;
  Eigen::Matrix<double, 11, 11> Hy;
  gy.head<8>() = Jq.transpose() * Fg.head<5>();
  gy.tail<3>() = Fg.tail<3>();
  const Eigen::Matrix<double, 8, 5> JtF = Jq.transpose().lazyProduct(FH.topLeftCorner<5, 5>());
  Eigen::Matrix<double, 8, 8> Htt = JtF.lazyProduct(Jq);
  for (int i = 0; i < 5; ++i) {
    const double w = Fg[i];
    if (w == 0) continue;
    Htt += w * Hq[i];
  }
  Hy.topLeftCorner<8, 8>() = Htt;
  Hy.topRightCorner<8, 3>() = Jq.transpose().lazyProduct(FH.topRightCorner<5, 3>());
  Hy.bottomLeftCorner<3, 8>() = Hy.topRightCorner<8, 3>().transpose();
  Hy.bottomRightCorner<3, 3>() = FH.bottomRightCorner<3, 3>();

  finishVertexDerivs<5>(gy, Hy, t0, t1, r0, r1, grad, hess);
  return Fv;
}

}  // namespace weft::sim
