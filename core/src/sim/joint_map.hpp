// The crossing joint map of a WeaveModel as pure functions (Panetta et al. 2019, X-shell joints;
// reference-notes §1.2): from a crossing's 9 DoFs [pos, omega, alpha, lenA, lenB] and the constant
// data of one segment end (source frame, label, offset, normal sign, source theta) to the end's
// terminal edge [x_a, x_b, theta]. Templated on the scalar (double, or Dual2 for exact Jacobians and
// Hessians). Rotations by the rotation vector omega (Rodrigues with Taylor series, exact to
// rounding for |omega| <= 7). Model units, radians. Internal header (not installed).
#pragma once
#include <Eigen/Core>
#include <cmath>

#include "sim/dual2.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/rod_stencils.hpp"

namespace weft::sim::jointmap {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSeries = 30;

// C(s) = cos(sqrt s), S(s) = sin(sqrt s)/sqrt s, H(s) = (1 - cos sqrt s)/s and their first two
// derivatives in s, by their Taylor series (exact to rounding for s <= 50, i.e. |omega| <= 7).
inline void rotationSeries(double s, double f[3][3]) {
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

inline Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& t) {
  Eigen::Vector3d a = std::abs(t[0]) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (a - a.dot(t) * t).normalized();
}

}  // namespace weft::sim::jointmap
