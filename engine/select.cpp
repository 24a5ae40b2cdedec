#include "engine/select.hpp"

#include "kernels/weights.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace lsproj {

KeyBracket narrowed(std::span<const double> key, std::size_t k, KeyBracket bracket, double a, double b) {
  const kernels::WeightCounts c = kernels::count_weights(key, a, b);
  if (c.at_least >= k) {
    if (a > bracket.lo) bracket.lo = a, bracket.at_least_lo = c.at_least;
  } else if (a < bracket.hi) {
    bracket.hi = a, bracket.at_least_hi = c.at_least;
  }
  const double above_b = kernels::just_above(b);  // key > b: key >= above_b
  if (c.above < k) {
    if (above_b < bracket.hi) bracket.hi = above_b, bracket.at_least_hi = c.above;
  } else if (above_b > bracket.lo) {
    bracket.lo = above_b, bracket.at_least_lo = c.above;
  }
  return bracket;
}

double kth_largest(std::span<const double> key, std::size_t k, KeyBracket b, std::span<double> scratch) {
  constexpr std::size_t kBracket = 48;
  for (int i = 0; i < 64 && b.at_least_lo - b.at_least_hi > kBracket; ++i) {
    const double mid = b.lo > 0.0 ? std::sqrt(b.lo) * std::sqrt(b.hi) : 0.5 * (b.lo + b.hi);
    if (!(mid > b.lo && mid < b.hi)) break;
    const std::size_t c = kernels::count_at_least(key, mid);
    (c >= k ? b.lo : b.hi) = mid;
    (c >= k ? b.at_least_lo : b.at_least_hi) = c;
  }
  const std::size_t in = kernels::keep_in_range(key, b.lo, b.hi, key, scratch);
  const auto kth = scratch.begin() + static_cast<std::ptrdiff_t>(k - b.at_least_hi - 1);
  std::nth_element(scratch.begin(), kth, scratch.begin() + static_cast<std::ptrdiff_t>(in), std::greater<>());
  return *kth;
}

}  // namespace lsproj
