#include "io/cad.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace lsproj::io {

double round_for_cad(double x) {
  if (!std::isfinite(x) || x == 0) return x;
  char text[40];
  std::snprintf(text, sizeof text, "%.9e", x);
  return std::strtod(text, nullptr);
}

BSplineSurface round_for_cad(BSplineSurface s) {
  for (auto& k : s.knots_u) k = round_for_cad(k);
  for (auto& k : s.knots_v) k = round_for_cad(k);
  for (auto& c : s.control)
    for (int d = 0; d < 3; ++d) c[d] = round_for_cad(c[d]);
  return s;
}

}  // namespace lsproj::io
