// Pass 1's far leaves weighed in single precision, with a rigorous error bound.
#pragma once

#include "engine/index.hpp"
#include "kernels/weights.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace lsproj {

// Sums over leaves in single precision, as intervals: c0 within c0 -+ c0_error, each c_a (relative
// to q) within c_error[a]; magnitude bounds sum alpha_i |p_i - q| per axis.
struct SingleSums {
  std::size_t leaves = 0;  // how many were summed
  double c0 = 0.0, c0_error = 0.0, c[3] = {0.0, 0.0, 0.0}, c_error[3] = {0.0, 0.0, 0.0},
         magnitude[3] = {0.0, 0.0, 0.0};
};

// Pass 1's leaves beyond a query's gathered ball, weighed in single precision (kernels::single_moments,
// about half the cost of double) with the error of kernels::single_moments_bound: bounds only, never
// results. The leaves summed are held, to be weighed again in double where their error matters.
class SingleLeaves {
 public:
  // For query q in its weight scale and gathered ball r2, with the caller's scratch (cleared).
  SingleLeaves(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
               std::vector<kernels::SingleLeaf>& pending, std::vector<std::uint32_t>& held);
  // False where the index or this query's scale leaves float's range: weigh in double.
  bool available() const { return available_; }
  // Defers leaf `node` (beyond the ball) to the next take(); false when not available.
  bool add(std::uint32_t node);
  std::size_t pending() const { return pending_.size(); }
  // Sums the deferred leaves, or the given ones (a block plan's): the node ids of those the kernel
  // would not sum (reaching into the ball, or outside the bound's analysis) go to `others`.
  SingleSums take(std::vector<std::uint32_t>& others);
  SingleSums take(std::span<const kernels::SingleLeaf> leaves, std::vector<std::uint32_t>& others);
  // Every leaf summed since the last clear.
  std::span<const std::uint32_t> leaves() const { return held_; }
  void clear();

 private:
  SinglePoints points_;
  std::vector<kernels::SingleLeaf>& pending_;
  std::vector<std::uint32_t>& held_;
  kernels::SingleQuery query_{};
  bool available_ = false;
};

}  // namespace lsproj
