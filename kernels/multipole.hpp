// The far field's algebra, written once for scalars and for SIMD batches alike: a node's
// second-order multipole and the bound of its Taylor remainder (engine/far_field, kernels/far_field).
#pragma once

#include "kernels/weights.hpp"

#include <cmath>

namespace lsproj::kernels {

// A node's second-order multipole for the weights 1 / (bias + s^2), s = |x|^2, at the offset
// x = (mean - q) / r of its mean from the query (units r, k = 1 / r^2): the expansion about the
// mean has no first-order term, and its second-order term is exact from the scatter matrix M.
template <class T>
struct Multipole {
  T phi, phi1, phi2;     // phi(s) and its first two derivatives in s
  T tr, mx[3], xmx;      // tr M, M x and x^T M x, M scaled by k
  T c0, c[3];            // the estimates of c0 and of c / r
  T c0_size, c_size[3];  // the sums of their terms' magnitudes (for rounding pads)
};

// cnt points, scatter sum (p - mean)(p - mean)^T as xx, xy, xz, yy, yz, zz (unscaled).
template <class T>
Multipole<T> multipole(T cnt, const T scatter[6], const T x[3], T k, T bias) {
  using std::abs;
  Multipole<T> p;
  const T s = x[0] * x[0] + x[1] * x[1] + x[2] * x[2], inv_d = T(1.0) / (bias + s * s), inv_d2 = inv_d * inv_d;
  p.phi = inv_d;
  p.phi1 = T(-2.0) * s * inv_d2;
  p.phi2 = (T(6.0) * s * s - T(2.0) * bias) * inv_d2 * inv_d;
  T m[6];
  for (int e = 0; e < 6; ++e) m[e] = scatter[e] * k;
  p.tr = m[0] + m[3] + m[5];
  p.mx[0] = m[0] * x[0] + m[1] * x[1] + m[2] * x[2];
  p.mx[1] = m[1] * x[0] + m[3] * x[1] + m[4] * x[2];
  p.mx[2] = m[2] * x[0] + m[4] * x[1] + m[5] * x[2];
  p.xmx = x[0] * p.mx[0] + x[1] * p.mx[1] + x[2] * p.mx[2];
  p.c0 = cnt * p.phi + p.phi1 * p.tr + T(2.0) * p.phi2 * p.xmx;
  p.c0_size = cnt * p.phi + abs(p.phi1) * p.tr + T(2.0) * abs(p.phi2 * p.xmx);
  for (int a = 0; a < 3; ++a) {
    p.c[a] = cnt * p.phi * x[a] + T(2.0) * p.phi1 * p.mx[a] + p.phi1 * p.tr * x[a] + T(2.0) * p.phi2 * x[a] * p.xmx;
    p.c_size[a] = abs(cnt * p.phi * x[a]) + abs(T(2.0) * p.phi1 * p.mx[a]) + abs(p.phi1 * p.tr * x[a]) +
                  abs(T(2.0) * p.phi2 * x[a] * p.xmx);
  }
  return p;
}

// (1/6) sup|D^3| with a margin for the rounding of the powers of rho it multiplies.
inline constexpr double kThirdWeightTerm = 1.0001 * kThirdDerivativeWeight / 6.0;
inline constexpr double kThirdMomentTerm = 1.0001 * kThirdDerivativeMoment / 6.0;

// Bound of the third-order Taylor remainder of a node's c (units of r) for every query whose
// offset from the expansion point is at most d: (1/6) sup|D^3 (alpha x)| (spread + d)(tr M + cnt d^2)
// at rho^-6 = inv_rho6, spread and d in units of r, tr M scaled by 1 / r^2, rho the node's
// distance (units of r) beyond the gathered ball.
template <class T>
T moment_remainder(T inv_rho6, T spread, T tr, T cnt, T d) {
  return T(kThirdMomentTerm) * inv_rho6 * (spread + d) * (tr + cnt * d * d);
}

}  // namespace lsproj::kernels
