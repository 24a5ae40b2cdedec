#include "engine/fast_path/fast_lsp.hpp"

#include "engine/fast_path/pass_one.hpp"
#include "engine/fast_path/s2_ball.hpp"
#include "kernels/weights.hpp"

#include <cmath>

namespace lsproj {

using namespace detail;

namespace {

// What pass 1's bounds decided for a query, one round of them at a time.
enum class Verdict {
  tighten,        // a decision is within the bounds' width: open more of the far field and ask again
  undecided,      // within rounding even of the exact sums: the direct evaluation decides
  returned,       // pass 1 is the returned pass, evaluated exactly into `out`
  direct,         // cheaper (or only possible) by the direct evaluation
  two_converged,  // pass 2 on the certain S2 converged
  more_passes,    // pass 2 did not converge: later passes shrink S2 in place
};

// One query through the fast path: pass 1 from bounds tightened round by round until its decisions
// (eps at K = 1, the set S2, eps at K = 2) are certain, then every later pass on S2.
class FastQuery {
 public:
  FastQuery(const SpatialIndex& index, const Vec3& q, const Vec3* dir, const EngineParams& prm,
            FastScratch& s, FastCounters& counters)
      : index_(index), q_(q), qa_{q.x(), q.y(), q.z()}, dir_(dir), prm_(prm), s_(s), counters_(counters) {
    const double d2_min = index.nearest_squared_distance(qa_);
    scale_ = kernels::weight_scale(d2_min, prm.h);
    alpha_max_ = weight(d2_min, scale_);
    r2_ = gathered_ball_squared_radius(d2_min, scale_);
  }

  bool run(const BlockPlan* plan, Projection& out) {
    // A ball holding much of the cloud (a far query, or h large against the cloud) makes pass 2 as
    // costly as the direct evaluation: leave such queries to it.
    if (box_max_squared_distance(index_.nodes()[0], qa_) <= r2_) return leave_to_direct();
    switch (heaviest_first()) {
      case Verdict::more_passes:
        return later_passes(out);
      case Verdict::direct:
        return false;
      default:
        break;
    }
    const std::size_t ball_limit = index_.size() / 4;
    PassOneBounds pass_one =
        plan && prm_.eps > 0.0
            ? PassOneBounds(index_, qa_, scale_, r2_, ball_limit, *plan, s_, counters_)
            : PassOneBounds(index_, qa_, scale_, r2_, ball_limit, prm_.eps == 0.0, s_, counters_);
    if (pass_one.overflowed()) return leave_to_direct();
    switch (decide_pass_one(pass_one, out)) {
      case Verdict::returned:
        return true;
      case Verdict::direct:
        return false;
      case Verdict::two_converged:
        return finish_at_pass_two(out);
      case Verdict::more_passes:
        return later_passes(out);
      case Verdict::tighten:
      case Verdict::undecided:
        break;
    }
    ++counters_.fallbacks;
    return false;
  }

 private:
  bool leave_to_direct() {
    ++counters_.direct_by_cost;
    return false;
  }

  Verdict decide_pass_one(PassOneBounds& pass_one, Projection& out) {
    for (std::size_t round = 0;; ++round) {
      ++counters_.refinement_rounds;
      const PassOne p1 = pass_one.bounds();
      if (p1.is_exact && !counted_exact_) {
        ++counters_.tightened;
        counted_exact_ = true;
      }
      const Verdict v = decide(p1, out);
      if (v != Verdict::tighten) return v;
      if (!tighten(pass_one, p1, round)) return Verdict::undecided;
    }
  }

  // Opens more of the far field; past a budget, all of it. False when it was exact already.
  bool tighten(PassOneBounds& pass_one, const PassOne& p1, std::size_t round) {
    if (p1.is_exact) return false;
    // With eps > 0 each round opens what fails a 4x smaller tolerance; with eps = 0 only c0
    // matters and the widest nodes go first.
    if (round >= 200)
      pass_one.open_all();
    else if (prm_.eps > 0.0)
      pass_one.refine_to(kOpenTolerance * std::pow(0.25, static_cast<double>(round + 1)));
    else
      pass_one.refine(std::max<std::size_t>(8, s_.far.size() / 32));
    return true;
  }

  // Pass 1's decisions from one round of bounds, in spec §4's order.
  Verdict decide(const PassOne& p1, Projection& out) {
    const auto [t1_lo, t1_hi] = t1_interval(p1.c, p1.c0.lo, p1.c0.hi, dir_);
    const Interval t1{t1_lo, t1_hi};
    // K = 1: eps-test against t = 0.
    const int converged1 = below(dir_ ? distance_to(t1, 0.0) : t1, prm_.eps);
    if (converged1 < 0) return Verdict::tighten;
    if (converged1 == 1) return return_pass_one(p1, StopReason::converged, out);
    if (!gathered_) {
      const Verdict v = choose_s2(p1, out);
      if (v != Verdict::more_passes) return v;
    }
    // K = 2: the eps-test of t_2 against t_1.
    const int converged2 = below(distance_to(t1, second_.t), prm_.eps);
    if (converged2 < 0) return Verdict::tighten;
    ++counters_.certified_decisions;
    return converged2 == 1 ? Verdict::two_converged : Verdict::more_passes;
  }

  // S2 = { alpha >= alpha_lim(1) }, or the m heaviest points where fewer than m would be kept
  // whatever alpha_lim is in its interval; once certain, gathered with pass 2 computed on it.
  Verdict choose_s2(const PassOne& p1, Projection& out) {
    // alpha_lim is monotone in alpha_mean = c0 / N (a few ulps of pad).
    const double n = static_cast<double>(p1.n);
    const double lim_lo = alpha_limit(1, p1.c0.lo / n, alpha_max_) * (1 - 8 * kUnit);
    const double lim_hi = alpha_limit(1, p1.c0.hi / n, alpha_max_) * (1 + 8 * kUnit);
    if (weight(r2_, scale_) >= lim_lo) return Verdict::undecided;  // cannot happen: r2 holds the largest S2
    const auto counts = kernels::count_weights({s_.ball.alpha.data(), s_.ball.size}, lim_lo, lim_hi);
    const std::size_t kept_at_most = counts.at_least;
    const bool ambiguous = kept_at_most > counts.above;  // some weight within [lim_lo, lim_hi]
    const bool heaviest = kept_at_most < prm_.min_support;
    if (ambiguous && !heaviest) return Verdict::tighten;
    if (heaviest && p1.n < prm_.min_support) return return_pass_one(p1, StopReason::min_support, out);
    if (prm_.max_iters < 2) return return_pass_one(p1, StopReason::max_iters, out);
    if (heaviest) {
      ++counters_.heaviest;
      if (!gather_heaviest(index_, qa_, scale_, prm_.min_support, s_))
        return leave_to_direct(), Verdict::direct;
    }
    // S2: without the ball's edge beyond it, or the heaviest set's lighter neighbours.
    return take_s2(heaviest ? kernels::just_below(s_.heaviest_bar) : lim_hi);
  }

  // S2, certain, as the ball's entries heavier than `above` in the index's order, with pass 2
  // computed on it.
  Verdict take_s2(double above) {
    counters_.certified_decisions += 2;
    kept_ = gather_in_index_order(s_, index_.points(), qa_, above);
    gathered_ = true;
    pass_result(set_moments(s_, kept_), q_, dir_, second_);
    return Verdict::more_passes;
  }

  // With eps = 0 no decision reads t_1, and alpha_lim of pass 1 is at least alpha_max / 11
  // (alpha_mean >= 0): where the m-th heaviest point weighs less than that, S2 is the m heaviest
  // points whatever the far field holds. `more_passes` with S2 gathered and pass 2 computed on it;
  // `tighten` where pass 1's bounds must decide (or the shortcut was not tried).
  Verdict heaviest_first() {
    const std::size_t m = prm_.min_support;
    if (prm_.eps != 0.0 || prm_.max_iters < 2 || m == 0 || index_.size() < m) return Verdict::tighten;
    if (s_.heaviest_skip > 0) {
      --s_.heaviest_skip;
      return Verdict::tighten;
    }
    if (!gather_heaviest(index_, qa_, scale_, m, s_)) return leave_to_direct(), Verdict::direct;
    const double least_limit = alpha_limit(1, 0.0, alpha_max_) * (1 - 8 * kUnit);
    if (!(s_.heaviest_bar < least_limit)) {
      s_.heaviest_skip = 31;
      return Verdict::tighten;
    }
    ++counters_.heaviest;
    ++counters_.heaviest_first;
    return take_s2(kernels::just_below(s_.heaviest_bar));
  }

  // Pass 1 as the returned pass, from its exact sums over the whole cloud.
  Verdict return_pass_one(const PassOne& p1, StopReason why, Projection& out) {
    if (prm_.fit != Fit::mean) return leave_to_direct(), Verdict::direct;  // a fit to the whole cloud
    if (!counted_exact_) ++counters_.tightened;
    ++counters_.pass_one_returned;
    kernels::Moments m = exact_pass_one(index_, qa_, scale_);
    m.alpha_max = alpha_max_;
    pass_result(m, q_, dir_, out);
    out.iterations = 1;
    out.support = p1.n;
    out.stop = why;
    return Verdict::returned;
  }

  bool finish_at_pass_two(Projection& out) {
    out = second_;
    out.iterations = 2;
    out.support = kept_;
    out.stop = StopReason::converged;
    if (prm_.fit != Fit::mean) fit_result(prm_, set_of(s_, kept_), q_, dir_, s_.normals, s_.fit_weights, out);
    return true;
  }

  // Pass 2 (not converged) onwards, each set the front of the last one in S2; only the returned pass
  // needs its point and direction.
  bool later_passes(Projection& out) {
    std::size_t size = kept_;
    double t = 0.0;
    for (std::uint32_t K = 2;; ++K) {
      const auto mom = set_moments(s_, size);
      const double t_k = pass_t(mom, dir_);
      const auto finish = [&](StopReason why) {
        pass_result(mom, q_, dir_, out);
        out.iterations = K;
        out.support = size;
        out.stop = why;
        if (prm_.fit != Fit::mean)
          fit_result(prm_, set_of(s_, size), q_, dir_, s_.normals, s_.fit_weights, out);
        return true;
      };
      if (K > 2 && std::abs(t - t_k) < prm_.eps) return finish(StopReason::converged);
      const double limit = alpha_limit(K, mom.c0 / static_cast<double>(size), mom.alpha_max);
      const std::size_t next = kernels::count_at_least(set_of(s_, size).alpha, limit);
      if (next < prm_.min_support) return finish(StopReason::min_support);
      if (K >= static_cast<std::uint32_t>(prm_.max_iters)) return finish(StopReason::max_iters);
      keep_at_least(s_, size, limit);
      size = next;
      t = t_k;
    }
  }

  const SpatialIndex& index_;
  const Vec3& q_;
  double qa_[3];
  const Vec3* dir_;
  const EngineParams& prm_;
  FastScratch& s_;
  FastCounters& counters_;
  kernels::WeightScale scale_{};
  double alpha_max_ = 0.0, r2_ = 0.0;
  bool counted_exact_ = false, gathered_ = false;
  std::size_t kept_ = 0;  // |S2|
  Projection second_;     // pass 2, computed exactly on S2 once S2 is certain
};

}  // namespace

bool project_fast(const SpatialIndex& index, const Vec3& q, const Vec3* dir, const EngineParams& prm,
                  FastScratch& s, Projection& out, FastCounters& counters, const BlockPlan* plan) {
  ++counters.queries;
  return FastQuery(index, q, dir, prm, s, counters).run(plan, out);
}

}  // namespace lsproj
