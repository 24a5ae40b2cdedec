#include "engine/fast_lsp.hpp"

#include "kernels/weights.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lsproj {

namespace {

constexpr double kUnit = std::numeric_limits<double>::epsilon();

struct Interval {
  double lo = 0.0, hi = 0.0;
};

// The weight of the kernels for a squared distance (the same operations, so the same bits).
double weight(double d2, const kernels::WeightScale& s) {
  const double u = d2 * s.inv_r2;
  return 1.0 / (s.bias + u * u);
}

Interval divide(Interval num, Interval den) {  // den > 0
  const double a = num.lo / den.lo, b = num.lo / den.hi, c = num.hi / den.lo, d = num.hi / den.hi;
  return {std::min({a, b, c, d}), std::max({a, b, c, d})};
}

Interval widen(Interval v, double relative) {
  const double pad = relative * std::max(std::abs(v.lo), std::abs(v.hi));
  return {v.lo - pad, v.hi + pad};
}

// Three-way answer of "x < eps" for x in an interval: 1 yes, 0 no, -1 unknown.
int below(Interval x, double eps) { return x.hi < eps ? 1 : x.lo >= eps ? 0 : -1; }

// Interval of |x - c| for x in v.
Interval distance_to(Interval v, double c) {
  if (c >= v.lo && c <= v.hi) return {0.0, std::max(v.hi - c, c - v.lo)};
  const double a = std::abs(v.lo - c), b = std::abs(v.hi - c);
  return {std::min(a, b), std::max(a, b)};
}

struct PassOne {
  Interval c0;
  Interval c[3];
  std::size_t n = 0;  // cloud size
};

// Pass 1: points of every leaf whose box reaches into the ball of squared radius r2 are weighed
// exactly, and those inside the ball are gathered; every other node contributes an interval,
// unless its weights spread by more than theta (relative), in which case it is opened. With
// gather false the ball already gathered is left as it is.
PassOne bound_pass_one(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
                       double theta, bool gather, FastScratch& s) {
  const auto& nodes = index.nodes();
  const CloudView pts = index.points();
  const auto order = index.order();
  const Vec3& o = index.origin();
  double near_c0 = 0.0, near_c[3] = {0.0, 0.0, 0.0};
  Interval far_c0, far_c[3];
  double magnitude[3] = {0.0, 0.0, 0.0};  // bound on sum |alpha_i (p_i - q)| for the rounding pad
  if (gather) s.ball.clear();
  s.stack.clear();
  s.stack.push_back(0);
  while (!s.stack.empty()) {
    const std::size_t i = s.stack.back();
    s.stack.pop_back();
    const IndexNode& nd = nodes[i];
    const std::size_t count = nd.end - nd.begin;
    if (count == 0) continue;
    const double dmin2 = box_min_squared_distance(nd, q);
    if (dmin2 > r2) {
      const double a_hi = weight(dmin2, scale), a_lo = weight(box_max_squared_distance(nd, q), scale);
      if (a_hi - a_lo <= theta * a_hi || a_hi * static_cast<double>(count) * 1e6 < near_c0 * kUnit) {
        const double cnt = static_cast<double>(count), mid = (a_hi + a_lo) / 2, half = (a_hi - a_lo) / 2;
        far_c0.lo += cnt * a_lo;
        far_c0.hi += cnt * a_hi;
        for (int a = 0; a < 3; ++a) {
          const double reach = std::max(std::abs(nd.lo[a] - q[a]), std::abs(nd.hi[a] - q[a]));
          const double sum = nd.sum[a] - cnt * (q[a] - o[a]);  // sum of (p_i - q) over the node
          const double pad = half * cnt * reach + 1e-9 * a_hi * (cnt * reach + std::abs(sum));
          far_c[a].lo += mid * sum - pad;
          far_c[a].hi += mid * sum + pad;
          magnitude[a] += a_hi * cnt * reach;
        }
        continue;
      }
    }
    if (!index.is_leaf(i)) {
      s.stack.push_back(2 * i + 2);
      s.stack.push_back(2 * i + 1);
      continue;
    }
    const std::span<const double> x = pts.x.subspan(nd.begin, count), y = pts.y.subspan(nd.begin, count),
                                  z = pts.z.subspan(nd.begin, count);
    s.alpha.resize(count);
    kernels::inverse_quartic_weights(x, y, z, q, scale, s.alpha);
    const auto m = kernels::weighted_moments(x, y, z, s.alpha, q);
    near_c0 += m.c0;
    near_c[0] += m.cx;
    near_c[1] += m.cy;
    near_c[2] += m.cz;
    for (std::size_t k = 0; k < count; ++k) {
      const double dx = x[k] - q[0], dy = y[k] - q[1], dz = z[k] - q[2];
      const double d2 = dx * dx + dy * dy + dz * dz;
      for (int a = 0; a < 3; ++a) magnitude[a] += s.alpha[k] * std::abs(a == 0 ? dx : a == 1 ? dy : dz);
      if (gather && d2 <= r2) s.ball.push_back({s.alpha[k], dx, dy, dz, order[nd.begin + k]});
    }
  }
  PassOne p;
  p.n = index.size();
  // The direct evaluation sums n terms in another order: its result lies within n u sum|terms|.
  const double sum_error = 2.0 * static_cast<double>(p.n) * kUnit;
  p.c0 = {near_c0 + far_c0.lo, near_c0 + far_c0.hi};
  p.c0 = {p.c0.lo * (1 - sum_error), p.c0.hi * (1 + sum_error)};
  for (int a = 0; a < 3; ++a) {
    const double pad = sum_error * magnitude[a];
    p.c[a] = {near_c[a] + far_c[a].lo - pad, near_c[a] + far_c[a].hi + pad};
  }
  return p;
}

// Interval of t_1: |m| for LSP, m . n for DP, from the intervals of c and c0.
Interval t_interval(const PassOne& p, const Vec3* dir) {
  Interval m[3];
  for (int a = 0; a < 3; ++a) m[a] = divide(p.c[a], p.c0);
  Interval t;
  if (dir) {
    for (int a = 0; a < 3; ++a) {
      const double u = m[a].lo * (*dir)[a], v = m[a].hi * (*dir)[a];
      t.lo += std::min(u, v);
      t.hi += std::max(u, v);
    }
  } else {
    double lo2 = 0.0, hi2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double nearest = m[a].lo > 0 ? m[a].lo : m[a].hi < 0 ? -m[a].hi : 0.0;
      const double farthest = std::max(std::abs(m[a].lo), std::abs(m[a].hi));
      lo2 += nearest * nearest;
      hi2 += farthest * farthest;
    }
    t = {std::sqrt(lo2), std::sqrt(hi2)};
  }
  return widen(t, 1e-12);
}

// Moments of the first n entries of the sorted ball, from the prefix sums.
kernels::Moments prefix_moments(const FastScratch& s, std::size_t n) {
  return {s.c0[n], s.cx[n], s.cy[n], s.cz[n], s.ball[0].alpha};
}

void step(const kernels::Moments& mom, const Vec3& q, const Vec3* dir, Projection& out) {
  const Vec3 m(mom.cx / mom.c0, mom.cy / mom.c0, mom.cz / mom.c0);
  if (dir) {
    out.t = m.dot(*dir);
    out.direction = *dir;
    out.point = q + out.t * *dir;
    return;
  }
  const double len = m.norm();
  out.t = len;
  out.direction = len > 0.0 ? Vec3(m / len) : Vec3::Zero();
  out.point = q + m;
}

// Number of leading entries of the sorted ball with alpha >= limit.
std::size_t kept_prefix(const FastScratch& s, std::size_t n, double limit) {
  const auto end = s.ball.begin() + static_cast<std::ptrdiff_t>(n);
  return static_cast<std::size_t>(std::partition_point(s.ball.begin(), end, [limit](const auto& c) { return c.alpha >= limit; }) - s.ball.begin());
}

// Sorts the gathered ball by weight (ties by original index), keeps its first `kept` entries (S2)
// and builds their prefix sums.
void sort_ball(FastScratch& s, std::size_t kept) {
  std::sort(s.ball.begin(), s.ball.end(), [](const auto& a, const auto& b) {
    return a.alpha > b.alpha || (a.alpha == b.alpha && a.index < b.index);
  });
  s.ball.resize(kept);
  s.c0.assign(kept + 1, 0.0);
  s.cx.assign(kept + 1, 0.0);
  s.cy.assign(kept + 1, 0.0);
  s.cz.assign(kept + 1, 0.0);
  for (std::size_t k = 0; k < kept; ++k) {
    const auto& c = s.ball[k];
    s.c0[k + 1] = s.c0[k] + c.alpha;
    s.cx[k + 1] = s.cx[k] + c.alpha * c.dx;
    s.cy[k + 1] = s.cy[k] + c.alpha * c.dy;
    s.cz[k + 1] = s.cz[k] + c.alpha * c.dz;
  }
}

}  // namespace

bool project_fast(const SpatialIndex& index, const Vec3& q, const Vec3* dir, const ResolvedParams& prm, FastScratch& s,
                  Projection& out, FastCounters& counters) {
  ++counters.queries;
  if (prm.max_iters < 2) {
    ++counters.fallbacks;
    ++counters.fallback_pass_one;
    return false;
  }
  const double qa[3] = {q.x(), q.y(), q.z()};
  const double d2_min = index.nearest_squared_distance(qa);
  const auto scale = kernels::weight_scale(d2_min, prm.h);
  const double alpha_max = weight(d2_min, scale);
  // alpha_lim of pass 1 is at least alpha_max / 11, so S2 lies in the ball where
  // bias + u^2 <= 11 (bias + u_min^2); a relative margin keeps rounding on the safe side.
  const double u_min = d2_min * scale.inv_r2;
  const double r2 = std::sqrt(10.0 * scale.bias + 11.0 * u_min * u_min) / scale.inv_r2 * (1.0 + 1e-9);

  // Pass-1 decisions from bounds, tightened once before giving the query to the direct path.
  std::size_t kept = 0;
  bool sorted = false, certified = false, pass_one_stop = false;
  Projection second;  // pass 2, computed exactly on S2 once S2 is known
  int converged2 = -1;
  for (double theta : {0.25, 0.02}) {
    if (theta != 0.25) ++counters.tightened;
    const PassOne p1 = bound_pass_one(index, qa, scale, r2, theta, !sorted, s);
    const Interval t1 = t_interval(p1, dir);
    // K = 1: eps-test against t = 0. A pass-1 stop returns pass 1's p*: leave it to the direct path.
    const int converged1 = below(dir ? distance_to(t1, 0.0) : t1, prm.eps);
    if (converged1 == 1) {
      pass_one_stop = true;
      break;
    }
    if (converged1 < 0) continue;
    if (!sorted) {
      // S2 = { alpha >= alpha_lim(1) }, alpha_lim monotone in alpha_mean = c0 / N (a few ulps of pad).
      const double n = static_cast<double>(p1.n);
      const double lim_lo = alpha_limit(1, p1.c0.lo / n, alpha_max) * (1 - 8 * kUnit);
      const double lim_hi = alpha_limit(1, p1.c0.hi / n, alpha_max) * (1 + 8 * kUnit);
      if (weight(r2, scale) >= lim_lo) continue;  // the ball might miss part of S2
      bool ambiguous = false;
      kept = 0;
      for (const auto& c : s.ball) {
        ambiguous = ambiguous || (c.alpha >= lim_lo && c.alpha <= lim_hi);
        kept += c.alpha > lim_hi;
      }
      if (ambiguous) continue;
      counters.certified_decisions += 2;
      if (kept < prm.min_support) {  // min-support at K = 1: pass 1's p* is returned
        pass_one_stop = true;
        break;
      }
      sort_ball(s, kept);
      sorted = true;
      step(prefix_moments(s, kept), q, dir, second);
    }
    // K = 2: the eps-test of t_2 against t_1, known only as an interval.
    converged2 = below(distance_to(t1, second.t), prm.eps);
    if (converged2 < 0) continue;
    ++counters.certified_decisions;
    certified = true;
    break;
  }
  if (!certified) {
    ++counters.fallbacks;
    ++(pass_one_stop ? counters.fallback_pass_one : counters.fallback_uncertain);
    return false;
  }
  if (converged2 == 1) {
    out = second;
    out.iterations = 2;
    out.support = kept;
    out.stop = StopReason::converged;
    return true;
  }

  // Pass 2 (not converged) onwards, each set a prefix of the sorted S2.
  std::size_t size = kept;
  double t = 0.0;
  for (std::uint32_t K = 2;; ++K) {
    const auto mom = prefix_moments(s, size);
    step(mom, q, dir, out);
    out.iterations = K;
    out.support = size;
    if (K > 2 && std::abs(t - out.t) < prm.eps) {
      out.stop = StopReason::converged;
      return true;
    }
    const double limit = alpha_limit(K, mom.c0 / static_cast<double>(size), mom.alpha_max);
    const std::size_t next = kept_prefix(s, size, limit);
    if (next < prm.min_support) {
      out.stop = StopReason::min_support;
      return true;
    }
    if (K >= static_cast<std::uint32_t>(prm.max_iters)) {
      out.stop = StopReason::max_iters;
      return true;
    }
    size = next;
    t = out.t;
  }
}

}  // namespace lsproj
