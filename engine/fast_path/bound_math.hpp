// Interval arithmetic of the fast path's certified decisions, the weight as the kernels compute it,
// and the opening test of its far field: the small pieces every stage of the fast path shares.
#pragma once

#include "engine/index.hpp"
#include "kernels/far_field.hpp"
#include "kernels/multipole.hpp"
#include "kernels/weights.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace lsproj::detail {

inline constexpr double kUnit = std::numeric_limits<double>::epsilon();
// The fourth-order remainder (units of r) a far node may keep without being opened: larger opens
// less but decides less often (docs/fast-path.md: tuning).
inline constexpr double kOpenTolerance = 1e-3;
// With eps = 0, the largest share of c0 (over the cloud's size) a far node may be bounded by
// without being opened in pass 1's descent. Pass 1 decides S2 through alpha_mean = c0 / N, so its
// bounds must narrow alpha_lim below the gap between the ball's weights around it; opening in the
// descent is cheaper than refinement rounds, which rescan the ball (docs/fast-path.md: tuning).
inline constexpr double kC0OpenTolerance = 1e-6;
// The remainder (units of h) a node may bring into a block's local expansion.
inline constexpr double kExpansionTolerance = 1e-3;
// The node id of a block's local expansion among the far nodes of a query.
inline constexpr std::uint32_t kExpansionNode = std::numeric_limits<std::uint32_t>::max();

struct Interval {
  double lo = 0.0, hi = 0.0;
};

// The weight of the kernels for a squared distance (the same operations, so the same bits).
inline double weight(double d2, const kernels::WeightScale& s) {
  const double u = d2 * s.inv_r2;
  return 1.0 / (s.bias + u * u);
}

inline Interval divide(Interval num, Interval den) {  // den > 0
  const double a = num.lo / den.lo, b = num.lo / den.hi, c = num.hi / den.lo, d = num.hi / den.hi;
  return {std::min({a, b, c, d}), std::max({a, b, c, d})};
}

inline Interval widen(Interval v, double relative) {
  const double pad = relative * std::max(std::abs(v.lo), std::abs(v.hi));
  return {v.lo - pad, v.hi + pad};
}

// Three-way answer of "x < eps" for a non-negative x (a distance) in an interval: 1 yes, 0 no,
// -1 unknown. With eps = 0 the answer is no whatever the interval (padding may reach below 0).
inline int below(Interval x, double eps) {
  if (eps <= 0.0) return 0;
  return x.hi < eps ? 1 : x.lo >= eps ? 0 : -1;
}

// Interval of |x - c| for x in v.
inline Interval distance_to(Interval v, double c) {
  if (c >= v.lo && c <= v.hi) return {0.0, std::max(v.hi - c, c - v.lo)};
  const double a = std::abs(v.lo - c), b = std::abs(v.hi - c);
  return {std::min(a, b), std::max(a, b)};
}

// Whether a node's fourth-order remainder in c (kernels::moment_remainder at d = 0, units of r,
// r^2 = 1 / inv_r2) is below `tolerance` for every query at squared distance >= dmin2 from its box:
// C rho^-7 S4 < tolerance with rho^2 = dmin2 / r^2, squared so that the test costs no division or
// root. It only chooses what to open: any answer is exact.
class SeparationTest {
 public:
  SeparationTest(double inv_r2, double tolerance)
      : k_(inv_r2),
        limit_((tolerance / kernels::kFourthMomentTerm) * (tolerance / kernels::kFourthMomentTerm)) {}
  bool operator()(const IndexNode& nd, double dmin2) const {
    const double u = dmin2 * k_, u2 = u * u, s4 = nd.fourth * k_ * k_;
    return s4 * s4 < limit_ * (u2 * u2 * u2 * u);
  }

 private:
  double k_;
  double limit_;  // (tolerance / ((1/24) sup|D^4 (alpha x)|))^2
};

inline kernels::FarQuery far_query(const SpatialIndex& index, const double q[3],
                                   const kernels::WeightScale& scale) {
  const Vec3& o = index.origin();
  return {{q[0], q[1], q[2]}, {o[0], o[1], o[2]}, scale};
}

}  // namespace lsproj::detail
