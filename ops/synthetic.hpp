// Generated scans of known surfaces (for the demo job, the tests and the benchmarks): points with
// Gaussian noise along the true normal, and the exact distance back to the true surface.
#pragma once

#include <lsproj/cloud.hpp>

#include <cstdint>
#include <random>

namespace lsproj {

// A portable random source: the same numbers from the same seed on every platform and library.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform();  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal();  // standard normal, Box-Muller
 private:
  std::mt19937_64 engine_;
};

// n points uniformly on the sphere of the given radius about the origin, each moved along its
// normal by N(0, sigma^2).
Cloud noisy_sphere(std::size_t n, double radius, double sigma, std::uint64_t seed);

// Unsigned distance from p to the sphere of the given radius about the origin.
double distance_to_sphere(const Vec3& p, double radius);

// An open surface with boundary: the height field z = a sin(2 pi x) sin(2 pi y) over the unit
// square, n points uniform in (x, y), each moved along the surface normal by N(0, sigma^2).
Cloud noisy_wave(std::size_t n, double amplitude, double sigma, std::uint64_t seed);

// Distance from p to that height field (closest point by Newton's method from the point below p).
double distance_to_wave(const Vec3& p, double amplitude);

// Points evenly spread on the unit sphere (Fibonacci lattice): symmetric, with no sampling noise.
Cloud fibonacci_sphere(std::size_t n, double radius);

}  // namespace lsproj
