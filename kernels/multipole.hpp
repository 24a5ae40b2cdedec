// The far field's algebra, written once for scalars and for SIMD batches alike: a node's
// third-order multipole and the bound of its Taylor remainder (engine/far_field, kernels/far_field).
#pragma once

#include "kernels/weights.hpp"

#include <cmath>

namespace lsproj::kernels {

// A node's third-order multipole for the weights 1 / (bias + s^2), s = |x|^2, at the offset
// x = (mean - q) / r of its mean from the query (units r, k = 1 / r^2, sk = 1 / r): the expansion
// about the mean has no first-order term, and its second- and third-order terms are exact from
// the scatter M and the third central moments T (the weight phi's derivatives phi1..phi3 in s):
//   c0 = cnt phi + phi1 tr M + 2 phi2 x^T M x + (4/3) phi3 T[x,x,x] + 2 phi2 t . x
//   c  = cnt phi x + 2 phi1 M x + x (phi1 tr M + 2 phi2 x^T M x) + 2 phi2 T[.,x,x] + phi1 t
//        + x ((4/3) phi3 T[x,x,x] + 2 phi2 t . x),          t_a = sum_b T_abb.
template <class T>
struct Multipole {
  T phi, phi1, phi2, phi3;  // phi(s) and its first three derivatives in s
  T tr, mx[3], xmx;         // tr M, M x and x^T M x, M scaled by k
  T abs3;                   // spread tr M: bounds sum |p - mean|^3 and every third moment's rounding
  T c0, c[3];               // the estimates of c0 and of c / r
  T c0_size, c_size[3];     // bounds on the sums of their terms' magnitudes (for rounding pads)
};

// A node's ten third moments are T_abc for these axes (xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz,
// zzz); kThirdIndex[a][b][c] is the entry of T_abc among them.
inline constexpr int kThirdAxes[10][3] = {{0, 0, 0}, {0, 0, 1}, {0, 0, 2}, {0, 1, 1}, {0, 1, 2},
                                          {0, 2, 2}, {1, 1, 1}, {1, 1, 2}, {1, 2, 2}, {2, 2, 2}};
inline constexpr int kThirdIndex[3][3][3] = {
    {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}}, {{1, 3, 4}, {3, 6, 7}, {4, 7, 8}}, {{2, 4, 5}, {4, 7, 8}, {5, 8, 9}}};

// cnt points, scatter sum (p - mean)(p - mean)^T as xx, xy, xz, yy, yz, zz and third moments
// sum (p - mean)^(x3) (unscaled); spread (units of r) bounds every |p - mean|, so spread tr M
// bounds sum |p - mean|^3 and the rounding of every third moment.
template <class T>
[[gnu::always_inline]] inline Multipole<T> multipole(T cnt, const T scatter[6], const T third[10],
                                                     const T x[3], T k, T sk, T bias, T spread) {
  using std::abs;
  Multipole<T> p;
  const T s = x[0] * x[0] + x[1] * x[1] + x[2] * x[2], s2 = s * s, inv_d = T(1.0) / (bias + s2),
          inv_d2 = inv_d * inv_d;
  p.phi = inv_d;
  p.phi1 = T(-2.0) * s * inv_d2;
  p.phi2 = (T(6.0) * s2 - T(2.0) * bias) * inv_d2 * inv_d;
  p.phi3 = T(24.0) * s * (bias - s2) * inv_d2 * inv_d2;
  T m[6];
  for (int e = 0; e < 6; ++e) m[e] = scatter[e] * k;
  p.tr = m[0] + m[3] + m[5];
  p.mx[0] = m[0] * x[0] + m[1] * x[1] + m[2] * x[2];
  p.mx[1] = m[1] * x[0] + m[3] * x[1] + m[4] * x[2];
  p.mx[2] = m[2] * x[0] + m[4] * x[1] + m[5] * x[2];
  p.xmx = x[0] * p.mx[0] + x[1] * p.mx[1] + x[2] * p.mx[2];
  p.abs3 = spread * p.tr;
  const T abs3 = p.abs3;
  // T[., x, x], T[x, x, x] and t, T scaled by k^(3/2).
  const T k3 = k * sk;
  T t3[10];
  for (int e = 0; e < 10; ++e) t3[e] = third[e] * k3;
  T txx[3], tv[3];
  for (int a = 0; a < 3; ++a) {
    T row[3];
    for (int b = 0; b < 3; ++b)
      row[b] =
          t3[kThirdIndex[a][b][0]] * x[0] + t3[kThirdIndex[a][b][1]] * x[1] + t3[kThirdIndex[a][b][2]] * x[2];
    txx[a] = row[0] * x[0] + row[1] * x[1] + row[2] * x[2];
    tv[a] = t3[kThirdIndex[a][0][0]] + t3[kThirdIndex[a][1][1]] + t3[kThirdIndex[a][2][2]];
  }
  const T txxx = txx[0] * x[0] + txx[1] * x[1] + txx[2] * x[2],
          tx = tv[0] * x[0] + tv[1] * x[1] + tv[2] * x[2];
  const T third0 = T(4.0 / 3.0) * p.phi3 * txxx + T(2.0) * p.phi2 * tx;
  // |T[x,x,x]| <= abs3 |x|^3, |t . x| <= abs3 |x|, |T[a,x,x]| <= abs3 |x|^2, |t_a| <= abs3; |x| <= (1 + s)
  // / 2.
  const T len = (T(1.0) + s) * T(0.5);
  const T third0_size = abs3 * (T(4.0 / 3.0) * abs(p.phi3) * s * len + T(2.0) * abs(p.phi2) * len);
  p.c0 = cnt * p.phi + p.phi1 * p.tr + T(2.0) * p.phi2 * p.xmx + third0;
  p.c0_size = cnt * p.phi + abs(p.phi1) * p.tr + T(2.0) * abs(p.phi2 * p.xmx) + third0_size;
  for (int a = 0; a < 3; ++a) {
    p.c[a] = cnt * p.phi * x[a] + T(2.0) * p.phi1 * p.mx[a] + p.phi1 * p.tr * x[a] +
             T(2.0) * p.phi2 * x[a] * p.xmx + T(2.0) * p.phi2 * txx[a] + p.phi1 * tv[a] + x[a] * third0;
    p.c_size[a] = abs(cnt * p.phi * x[a]) + abs(T(2.0) * p.phi1 * p.mx[a]) + abs(p.phi1 * p.tr * x[a]) +
                  abs(T(2.0) * p.phi2 * x[a] * p.xmx) + abs3 * (T(2.0) * abs(p.phi2) * s + abs(p.phi1)) +
                  abs(x[a]) * third0_size;
  }
  return p;
}

// (1/6) sup|D^3| and (1/24) sup|D^4| with a margin for the rounding of the powers of rho they multiply.
inline constexpr double kThirdWeightTerm = 1.0001 * kThirdDerivativeWeight / 6.0;
inline constexpr double kThirdMomentTerm = 1.0001 * kThirdDerivativeMoment / 6.0;
inline constexpr double kFourthWeightTerm = 1.0001 * kFourthDerivativeWeight / 24.0;
inline constexpr double kFourthMomentTerm = 1.0001 * kFourthDerivativeMoment / 24.0;

// Bound of sum |e_i|^4 over a node's points for e_i = a_i - d (a_i the offsets from the mean, d a
// vector of length at most dl, all in units of r): sum |a|^4 - 4 t . d + 4 d^T M d + 2 |d|^2 tr M + cnt |d|^4
// with |t . d| <= abs3 dl and d^T M d <= tr M dl^2.
template <class T>
T fourth_moment_bound(T s4, T abs3, T tr, T cnt, T dl) {
  const T d2 = dl * dl;
  return s4 + T(4.0) * abs3 * dl + T(6.0) * tr * d2 + cnt * d2 * d2;
}

// Bound of the fourth-order Taylor remainder of a node's c (units of r) for every query whose
// offset from the expansion point is at most dl: (1/24) sup|D^4 (alpha x)| sum |e_i|^4 at
// rho^-7 = inv_rho7, rho the node's distance (units of r) beyond the gathered ball.
template <class T>
T moment_remainder(T inv_rho7, T s4, T abs3, T tr, T cnt, T dl) {
  return T(kFourthMomentTerm) * inv_rho7 * fourth_moment_bound(s4, abs3, tr, cnt, dl);
}

}  // namespace lsproj::kernels
