// The k-th largest entry of a key from a bracket around it: the selection the fast path's m-th
// weight and the fit's core share. Vectorised counts narrow the bracket by bisection to a few
// entries, whose selection ends it (a selection over all the entries was most of a query's time).
#pragma once

#include <cstddef>
#include <span>

namespace lsproj {

// The k-th largest lies in [lo, hi): at_least_lo >= k entries are at least lo, at_least_hi < k at
// least hi.
struct KeyBracket {
  double lo, hi;
  std::size_t at_least_lo, at_least_hi;
};

// `bracket` narrowed by the counts at a and just above b (a <= b, a guess of the k-th either side
// of it), in one pass over the key.
KeyBracket narrowed(std::span<const double> key, std::size_t k, KeyBracket bracket, double a, double b);

// The k-th largest of `key` (1 <= k <= its size) within `bracket`; `scratch` holds as many entries
// as key.
double kth_largest(std::span<const double> key, std::size_t k, KeyBracket bracket, std::span<double> scratch);

}  // namespace lsproj
