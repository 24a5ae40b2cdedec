// The pass-2 ball S2 of the fast path: its candidates sorted by weight with prefix sums, so that
// every later pass is a prefix of it, and the pass-1 min-support set of the m heaviest points.
#pragma once

#include "engine/fast_scratch.hpp"
#include "engine/fit.hpp"
#include "engine/index.hpp"
#include "kernels/weights.hpp"

#include <cstddef>

namespace lsproj {

// Distance from q to its m-th nearest point of the indexed cloud (1 <= m), by the exact k-nearest
// descent of the pass-1 min-support rule, ranking by the weights of scale h (> 0, about the
// spacing: weights then stay distinct far out); 0 where m exceeds a quarter of the cloud.
double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h,
                            FastScratch& scratch);

namespace detail {

// Moments of the first n entries of the sorted ball, from the prefix sums.
kernels::Moments prefix_moments(const FastScratch& s, std::size_t n);
// Number of leading entries of the sorted ball with alpha >= limit.
std::size_t kept_prefix(const FastScratch& s, std::size_t n, double limit);
// The first n entries of the sorted ball as the fit reads them.
FitSet prefix_set(FastScratch& s, std::size_t n);
// Sorts the gathered ball by weight (ties by original index), keeps its first `kept` entries (S2)
// and builds their prefix sums.
void sort_ball(FastScratch& s, std::size_t kept);
// Spec §4's pass-1 min-support set (the m heaviest points for q, ties included) into s.ball; false
// when it holds over a quarter of the cloud (the direct evaluation is cheaper then).
bool gather_heaviest(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                     std::size_t m, FastScratch& s);

}  // namespace detail
}  // namespace lsproj
