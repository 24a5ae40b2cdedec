#include "engine/synthetic.hpp"

#include <cmath>
#include <numbers>

namespace lsproj {

double Random::uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

double Random::normal() {
  const double u1 = 1.0 - uniform();  // (0, 1]
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

Cloud noisy_sphere(std::size_t n, double radius, double sigma, std::uint64_t seed) {
  Random rng(seed);
  Cloud c;
  c.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double z = rng.uniform(-1.0, 1.0);
    const double phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
    const double r = std::sqrt(1.0 - z * z);
    const Vec3 normal(r * std::cos(phi), r * std::sin(phi), z);
    const Vec3 p = (radius + sigma * rng.normal()) * normal;
    c.x[i] = p.x();
    c.y[i] = p.y();
    c.z[i] = p.z();
  }
  return c;
}

double distance_to_sphere(const Vec3& p, double radius) { return std::abs(p.norm() - radius); }

}  // namespace lsproj
