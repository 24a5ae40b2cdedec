// The pass-2 ball S2 of the fast path: every later pass keeps the front of it, and the pass-1
// min-support set of the m heaviest points.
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

// Sorts the ball by original index (a stable radix sort a byte at a time): the order every later
// step keeps, a function of the set alone, so that neither the walk that gathered it (a block plan,
// a refinement) nor the thread count nor the memory budget changes a bit of the result.
void sort_by_index(FastScratch& s);
// Moments of the first n entries of the ball, summed in its order.
kernels::Moments ball_moments(const FastScratch& s, std::size_t n);
// How many of the first n entries have alpha >= limit.
std::size_t count_at_least(const FastScratch& s, std::size_t n, double limit);
// Moves those entries to the front, in their order (each pass's set is the front of the last's).
void keep_at_least(FastScratch& s, std::size_t n, double limit);
// The first n entries as the fit reads them. In index order: the direct evaluation hands the fit
// its set in the cloud's order, so both fit the same numbers in the same order and give the same bits.
FitSet fit_set(FastScratch& s, std::size_t n);
// Spec §4's pass-1 min-support set (the m heaviest points for q, ties included) into s.ball; false
// when it holds over a quarter of the cloud (the direct evaluation is cheaper then).
bool gather_heaviest(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                     std::size_t m, FastScratch& s);

}  // namespace detail
}  // namespace lsproj
