// Generated scans of known surfaces (for the demo job, the tests and the benchmarks): points with
// Gaussian noise along the true normal, and the exact distance back to the true surface.
#pragma once

#include <lsproj/cloud.hpp>

#include <cstdint>
#include <random>
#include <vector>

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

// Analytic patches for surface fitting (the tests and perf/surface_fit): a map of (s, t) in [0, 1]^2
// onto a patch of a known surface, extended smoothly beyond the square for a cloud wider than the
// boundary; the distance from any point to the whole surface.
enum class PatchShape {
  folded_cylinder,  // 252 degrees of a cylinder of radius 1 and length 2: folds over every plane
  sphere_cap,       // 1.2 x 1 radians of longitude and latitude on the unit sphere
  torus,            // a quarter turn round the axis of a torus (R = 1, r = 0.4), 3/4 round the tube
  wave,             // the height field of noisy_wave with amplitude 0.15
  bowl,             // 2.8 x 2.2 radians of the unit sphere: a deep bowl
  saddle,           // z = (x^2 - y^2) / 2 over [-1, 1]^2
  helicoid,         // 1.5 turns of (r cos a, r sin a, 0.3 a), r in [0.2, 1]: a long, twisted strip
  cone,             // 3/4 round a cone of half-angle atan(1/2), height 0.3 to 1.3
};
Vec3 patch_point(PatchShape shape, double s, double t);
double distance_to_patch(PatchShape shape, const Vec3& p);
// n points at (s, t) uniform in [-margin, 1 + margin]^2, moved along the normal by N(0, sigma^2).
Cloud noisy_patch(PatchShape shape, std::size_t n, double sigma, double margin, std::uint64_t seed);
// The boundary of the [0, 1]^2 patch: per_side points along each side, corners at 0, per_side,
// 2 per_side and 3 per_side, counter-clockwise in (s, t).
std::vector<Vec3> patch_outline(PatchShape shape, std::size_t per_side);

// Points evenly spread on the unit sphere (Fibonacci lattice): symmetric, with no sampling noise.
Cloud fibonacci_sphere(std::size_t n, double radius);

}  // namespace lsproj
