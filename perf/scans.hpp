// The generated scan the benchmarks share: the height field z = 100 sin(2 pi x/1000) sin(2 pi y/1000)
// mm over 1000 x 1000 mm, n points, Gaussian noise of 0.4 x spacing along the normal.
#pragma once

#include "ops/synthetic.hpp"

#include <cmath>

namespace lsproj::perf {

inline Cloud benchmark_scan(std::size_t n) {
  const double spacing_guess = 1000.0 / std::sqrt(static_cast<double>(n));
  Cloud cloud = noisy_wave(n, 0.1, 0.4 * spacing_guess / 1000.0, 1);
  for (auto* col : {&cloud.x, &cloud.y, &cloud.z})
    for (auto& v : *col) v *= 1000.0;  // millimetres
  return cloud;
}

// Distance from a point (mm) to the scan's true surface.
inline double benchmark_distance(const Vec3& p_mm) {
  return 1000.0 * distance_to_wave(p_mm / 1000.0, 0.1);
}

}  // namespace lsproj::perf
