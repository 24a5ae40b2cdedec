// The pass-2 ball S2 of the fast path: every later pass keeps the front of it, and the pass-1
// min-support set of the m heaviest points.
#pragma once

#include "engine/fast_path/fast_scratch.hpp"
#include "engine/fit.hpp"
#include "engine/index.hpp"
#include "kernels/weights.hpp"

#include <cmath>
#include <cstddef>
#include <limits>

namespace lsproj {

// Distance from q to its m-th nearest point of the indexed cloud (1 <= m), by the exact k-nearest
// descent of the pass-1 min-support rule, ranking by the weights of scale h (> 0, about the
// spacing: weights then stay distinct far out); 0 where m exceeds a quarter of the cloud.
double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h,
                            FastScratch& scratch);

namespace detail {

// The ball's entries heavier than `above`, in the index's order (that of its reordered points), into
// the set's columns with their offsets from q (pts: the index's points); returns how many. The order every
// later step keeps is a function of the set alone (the tree is a function of the points), so neither the walk
// that gathered it (a block plan, a refinement) nor the thread count nor the memory budget changes a bit of
// the result.
std::size_t gather_in_index_order(FastScratch& s, const CloudView& pts, const double q[3], double above);
// The first n entries of the set's columns. The fit reads them in this order, the index's: the
// direct evaluation runs on the index's points and hands the fit its set in that order too, so
// both give the same bits.
FitSet set_of(const FastScratch& s, std::size_t n);
// Moments of the first n entries of the set, relative to q.
kernels::Moments set_moments(const FastScratch& s, std::size_t n);
// Keeps, in order, those of the first n entries with alpha >= limit at the front (each pass's set
// is the front of the last's); returns how many.
std::size_t keep_at_least(FastScratch& s, std::size_t n, double limit);
// Spec §4's pass-1 min-support set (the m heaviest points for q, ties included) into s.ball with
// some lighter entries, the m-th weight into s.heaviest_bar: the set is the entries at least that
// heavy, gather_in_index_order(s, pts, q, kernels::just_below(s.heaviest_bar)). False when it holds over a
// quarter of the cloud (the direct evaluation is cheaper then). The last call's m-th distance (s.heaviest_d2)
// guesses a ball that holds the set, as nearby queries' sets mostly do: the same set, only sooner.
bool gather_heaviest(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                     std::size_t m, FastScratch& s);
// Appends the points of leaf `nd` whose weights (s.alpha, the kernel's, in the leaf's order) are at
// least `edge` to the ball, as the leaf's run.
void append_at_least(FastScratch& s, const IndexNode& nd, double edge);

}  // namespace detail
}  // namespace lsproj
