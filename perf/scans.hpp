// The generated scan the benchmarks share: the height field z = 100 sin(2 pi x/1000) sin(2 pi y/1000)
// mm over 1000 x 1000 mm, n points, Gaussian noise of 0.4 x spacing along the normal.
#pragma once

#include "io/format.hpp"
#include "ops/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <string>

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

// The scan of the out-of-core and cluster benchmarks, written as binary PLY (x y z doubles) without
// holding it: the wave of lsproj demo on the unit square, noise a quarter of the mean spacing along
// the normals, in chunks of a million points, each with its own seed (from first_seed on).
inline void write_wave_scan(const std::string& path, std::size_t n, std::size_t first_seed = 1) {
  const double sigma = 0.25 / std::sqrt(static_cast<double>(n));
  Cloud schema;
  auto sink = io::open_sink(path, schema, n, io::Layout{}, {});
  constexpr std::size_t kChunk = 1000000;
  for (std::size_t start = 0, seed = first_seed; start < n; start += kChunk, ++seed)
    sink->write(noisy_wave(std::min(kChunk, n - start), 0.1, sigma, seed));
  sink->commit();
}

}  // namespace lsproj::perf
