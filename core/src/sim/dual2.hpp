// Second-order forward-mode automatic differentiation on a fixed number N of variables.
//
// Dual2<N> carries a value, its gradient (N) and its Hessian (packed upper triangle, N(N+1)/2)
// with respect to N seeded variables. It is used only on small stencils (N <= 8) where the
// packed O(N^2) propagation is cheap; the energies are written once as templates over the
// scalar type and evaluated with double (values only) or Dual2 (value, gradient, Hessian).
// V3<T> is the tiny 3-vector used by those templates. Internal header (not installed).
#pragma once
#include <Eigen/Core>
#include <array>
#include <cmath>

namespace weft::sim {

template <int N>
struct Dual2 {
  static constexpr int kP = N * (N + 1) / 2;
  double v = 0;
  std::array<double, N> g{};
  std::array<double, kP> h{};

  Dual2() = default;
  Dual2(double value) : v(value) {}  // NOLINT: constants promote implicitly
  static Dual2 variable(double value, int i) {
    Dual2 d(value);
    d.g[i] = 1.0;
    return d;
  }
  // Hessian entry (i, j), any order.
  double hess(int i, int j) const {
    if (i > j) std::swap(i, j);
    return h[i * N - i * (i - 1) / 2 + (j - i)];
  }
};

// --- unary chain rule: f(a) with f0 = f(a.v), f1 = f'(a.v), f2 = f''(a.v)
template <int N>
inline Dual2<N> chain1(const Dual2<N>& a, double f0, double f1, double f2) {
  Dual2<N> r(f0);
  for (int i = 0; i < N; ++i) r.g[i] = f1 * a.g[i];
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j, ++k) r.h[k] = f1 * a.h[k] + f2 * a.g[i] * a.g[j];
  return r;
}

template <int N>
inline Dual2<N> operator+(const Dual2<N>& a, const Dual2<N>& b) {
  Dual2<N> r(a.v + b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] + b.g[i];
  for (int k = 0; k < Dual2<N>::kP; ++k) r.h[k] = a.h[k] + b.h[k];
  return r;
}
template <int N>
inline Dual2<N> operator-(const Dual2<N>& a, const Dual2<N>& b) {
  Dual2<N> r(a.v - b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] - b.g[i];
  for (int k = 0; k < Dual2<N>::kP; ++k) r.h[k] = a.h[k] - b.h[k];
  return r;
}
template <int N>
inline Dual2<N> operator-(const Dual2<N>& a) {
  Dual2<N> r(-a.v);
  for (int i = 0; i < N; ++i) r.g[i] = -a.g[i];
  for (int k = 0; k < Dual2<N>::kP; ++k) r.h[k] = -a.h[k];
  return r;
}
template <int N>
inline Dual2<N> operator*(const Dual2<N>& a, double s) {
  Dual2<N> r(a.v * s);
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] * s;
  for (int k = 0; k < Dual2<N>::kP; ++k) r.h[k] = a.h[k] * s;
  return r;
}
template <int N>
inline Dual2<N> operator*(double s, const Dual2<N>& a) { return a * s; }
template <int N>
inline Dual2<N> operator+(const Dual2<N>& a, double s) {
  Dual2<N> r = a;
  r.v += s;
  return r;
}
template <int N>
inline Dual2<N> operator+(double s, const Dual2<N>& a) { return a + s; }
template <int N>
inline Dual2<N> operator-(const Dual2<N>& a, double s) { return a + (-s); }
template <int N>
inline Dual2<N> operator-(double s, const Dual2<N>& a) { return (-a) + s; }
template <int N>
inline Dual2<N> operator*(const Dual2<N>& a, const Dual2<N>& b) {
  Dual2<N> r(a.v * b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.v * b.g[i] + b.v * a.g[i];
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j, ++k)
      r.h[k] = a.v * b.h[k] + b.v * a.h[k] + a.g[i] * b.g[j] + b.g[i] * a.g[j];
  return r;
}
template <int N>
inline Dual2<N> inverse(const Dual2<N>& a) {
  const double iv = 1.0 / a.v;
  return chain1(a, iv, -iv * iv, 2 * iv * iv * iv);
}
template <int N>
inline Dual2<N> operator/(const Dual2<N>& a, const Dual2<N>& b) { return a * inverse(b); }
template <int N>
inline Dual2<N> operator/(const Dual2<N>& a, double s) { return a * (1.0 / s); }
template <int N>
inline Dual2<N> operator/(double s, const Dual2<N>& a) { return inverse(a) * s; }

template <int N>
inline Dual2<N> sqrt(const Dual2<N>& a) {
  const double s = std::sqrt(a.v);
  return chain1(a, s, 0.5 / s, -0.25 / (s * a.v));
}
template <int N>
inline Dual2<N> sin(const Dual2<N>& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return chain1(a, s, c, -s);
}
template <int N>
inline Dual2<N> cos(const Dual2<N>& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return chain1(a, c, -s, -c);
}
// atan2(y, x) with its exact first and second partial derivatives.
template <int N>
inline Dual2<N> atan2(const Dual2<N>& y, const Dual2<N>& x) {
  const double r = x.v * x.v + y.v * y.v, r2 = r * r;
  const double fy = x.v / r, fx = -y.v / r;
  const double fyy = -2 * x.v * y.v / r2, fxx = 2 * x.v * y.v / r2, fxy = (y.v * y.v - x.v * x.v) / r2;
  Dual2<N> o(std::atan2(y.v, x.v));
  for (int i = 0; i < N; ++i) o.g[i] = fy * y.g[i] + fx * x.g[i];
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j, ++k)
      o.h[k] = fy * y.h[k] + fx * x.h[k] + fyy * y.g[i] * y.g[j] + fxx * x.g[i] * x.g[j] +
               fxy * (y.g[i] * x.g[j] + x.g[i] * y.g[j]);
  return o;
}

// Embeds a Dual2<M> in Dual2<N> (M <= N): its variables become variables o .. o+M-1.
template <int N, int M>
inline Dual2<N> lift(const Dual2<M>& a, int o) {
  Dual2<N> r(a.v);
  for (int i = 0; i < M; ++i) r.g[o + i] = a.g[i];
  for (int i = 0; i < M; ++i)
    for (int j = i; j < M; ++j) {
      const int I = o + i, J = o + j;
      r.h[I * N - I * (I - 1) / 2 + (J - I)] = a.hess(i, j);
    }
  return r;
}

inline double value(double a) { return a; }
template <int N>
inline double value(const Dual2<N>& a) { return a.v; }

// --- tiny 3-vector over a scalar type
template <class T>
struct V3 {
  T x, y, z;
  V3() = default;
  V3(const T& a, const T& b, const T& c) : x(a), y(b), z(c) {}
  template <class D>
  explicit V3(const Eigen::MatrixBase<D>& v) : x(v[0]), y(v[1]), z(v[2]) {}
  Eigen::Vector3d val() const { return Eigen::Vector3d(value(x), value(y), value(z)); }
};
template <class T, class U>
inline auto dot(const V3<T>& a, const V3<U>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class T, class U>
inline auto cross(const V3<T>& a, const V3<U>& b) {
  using R = decltype(a.y * b.z);
  return V3<R>(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
// a*b - c*d in one pass (the same operations, in the same order, as the two products and the
// difference; avoids the temporaries in the cross products of the stencils).
template <int N>
inline Dual2<N> mulSub(const Dual2<N>& a, const Dual2<N>& b, const Dual2<N>& c, const Dual2<N>& d) {
  Dual2<N> r(a.v * b.v - c.v * d.v);
  for (int i = 0; i < N; ++i) r.g[i] = (a.v * b.g[i] + b.v * a.g[i]) - (c.v * d.g[i] + d.v * c.g[i]);
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j, ++k)
      r.h[k] = (a.v * b.h[k] + b.v * a.h[k] + a.g[i] * b.g[j] + b.g[i] * a.g[j]) -
               (c.v * d.h[k] + d.v * c.h[k] + c.g[i] * d.g[j] + d.g[i] * c.g[j]);
  return r;
}
template <int N>
inline V3<Dual2<N>> cross(const V3<Dual2<N>>& a, const V3<Dual2<N>>& b) {
  return V3<Dual2<N>>(mulSub(a.y, b.z, a.z, b.y), mulSub(a.z, b.x, a.x, b.z), mulSub(a.x, b.y, a.y, b.x));
}

template <class T, class U>
inline auto operator+(const V3<T>& a, const V3<U>& b) {
  using R = decltype(a.x + b.x);
  return V3<R>(a.x + b.x, a.y + b.y, a.z + b.z);
}
template <class T, class U>
inline auto operator-(const V3<T>& a, const V3<U>& b) {
  using R = decltype(a.x - b.x);
  return V3<R>(a.x - b.x, a.y - b.y, a.z - b.z);
}
template <class T, class S>
inline auto scale(const V3<T>& a, const S& s) {
  using R = decltype(a.x * s);
  return V3<R>(a.x * s, a.y * s, a.z * s);
}

// Parallel transport of u from unit tangent a to unit tangent b (the minimal rotation taking a
// to b), as the rational expression c u + (a x b) x u + ((a x b).u / (1 + c)) (a x b), c = a.b.
template <class TA, class TB, class TU>
inline auto parallelTransport(const V3<TA>& a, const V3<TB>& b, const V3<TU>& u) {
  auto c = dot(a, b);
  auto bx = cross(a, b);
  auto k = dot(bx, u) / (1.0 + c);
  return scale(u, c) + cross(bx, u) + scale(bx, k);
}

}  // namespace weft::sim
