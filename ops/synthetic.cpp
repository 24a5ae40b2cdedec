#include "ops/synthetic.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <numbers>

namespace lsproj {

double Random::uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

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

double distance_to_sphere(const Vec3& p, double radius) {
  return std::abs(p.norm() - radius);
}

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

struct WaveJet {  // value and first/second derivatives of the height field at (u, v)
  double f, fu, fv, fuu, fvv, fuv;
};

WaveJet wave_at(double a, double u, double v) {
  const double su = std::sin(kTwoPi * u), cu = std::cos(kTwoPi * u), sv = std::sin(kTwoPi * v),
               cv = std::cos(kTwoPi * v);
  const double k = kTwoPi, k2 = k * k;
  return {a * su * sv,       a * k * cu * sv,   a * k * su * cv,
          -a * k2 * su * sv, -a * k2 * su * sv, a * k2 * cu * cv};
}
}  // namespace

Cloud noisy_wave(std::size_t n, double amplitude, double sigma, std::uint64_t seed) {
  Random rng(seed);
  Cloud c;
  c.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double u = rng.uniform(), v = rng.uniform();
    const auto j = wave_at(amplitude, u, v);
    const Vec3 normal = Vec3(-j.fu, -j.fv, 1.0).normalized();
    const Vec3 p = Vec3(u, v, j.f) + sigma * rng.normal() * normal;
    c.x[i] = p.x();
    c.y[i] = p.y();
    c.z[i] = p.z();
  }
  return c;
}

double distance_to_wave(const Vec3& p, double amplitude) {
  // Minimise g(u, v) = |S(u, v) - p|^2 / 2 with Newton's method; the gradient is (S - p) . S_u etc.
  double u = p.x(), v = p.y();
  for (int it = 0; it < 30; ++it) {
    const auto j = wave_at(amplitude, u, v);
    const Vec3 r(u - p.x(), v - p.y(), j.f - p.z());
    const Vec3 Su(1, 0, j.fu), Sv(0, 1, j.fv);
    const double gu = r.dot(Su), gv = r.dot(Sv);
    const double huu = Su.dot(Su) + r.z() * j.fuu, hvv = Sv.dot(Sv) + r.z() * j.fvv,
                 huv = Su.dot(Sv) + r.z() * j.fuv;
    const double det = huu * hvv - huv * huv;
    if (!(det > 0)) break;
    const double du = (hvv * gu - huv * gv) / det, dv = (huu * gv - huv * gu) / det;
    u -= du;
    v -= dv;
    if (std::abs(du) + std::abs(dv) < 1e-15) break;
  }
  const auto j = wave_at(amplitude, u, v);
  return (Vec3(u, v, j.f) - p).norm();
}

Cloud fibonacci_sphere(std::size_t n, double radius) {
  Cloud c;
  c.resize(n);
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / static_cast<double>(n);
    const double r = std::sqrt(1.0 - z * z), phi = golden * static_cast<double>(i);
    c.x[i] = radius * r * std::cos(phi);
    c.y[i] = radius * r * std::sin(phi);
    c.z[i] = radius * z;
  }
  return c;
}

Vec3 patch_point(PatchShape shape, double s, double t) {
  const double pi = std::numbers::pi;
  switch (shape) {
    case PatchShape::folded_cylinder: {
      const double a = -0.2 * pi + 1.4 * pi * s;
      return {std::cos(a), 2.0 * t, std::sin(a)};
    }
    case PatchShape::sphere_cap: {
      const double lon = 1.2 * (s - 0.5), lat = 1.0 * (t - 0.5);
      return {std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
    }
    case PatchShape::torus: {
      const double a = 0.5 * pi * s, b = -0.75 * pi + 1.5 * pi * t;
      const double ring = 1.0 + 0.4 * std::cos(b);
      return {ring * std::cos(a), ring * std::sin(a), 0.4 * std::sin(b)};
    }
    case PatchShape::wave:
      return {s, t, wave_at(0.15, s, t).f};
    case PatchShape::bowl: {
      const double lon = 2.8 * (s - 0.5), lat = 2.2 * (t - 0.5);
      return {std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
    }
    case PatchShape::saddle: {
      const double x = 2 * s - 1, y = 2 * t - 1;
      return {x, y, 0.5 * (x * x - y * y)};
    }
    case PatchShape::helicoid: {
      const double a = 3 * pi * (s - 0.5), r = 0.2 + 0.8 * t;
      return {r * std::cos(a), r * std::sin(a), 0.3 * a};
    }
    case PatchShape::cone: {
      const double a = 1.5 * pi * (s - 0.5), h = 0.3 + t;
      return {0.5 * h * std::cos(a), 0.5 * h * std::sin(a), h};
    }
  }
  return Vec3::Zero();
}

namespace {
// The distance to a patch's surface (extended past [0, 1]^2) by Gauss-Newton on (s, t) from the
// nearest of a coarse grid, with central differences: for the shapes without a closed form.
double distance_by_newton(PatchShape shape, const Vec3& p) {
  double s = 0.5, t = 0.5, best = std::numeric_limits<double>::infinity();
  for (int i = -4; i <= 24; ++i)
    for (int j = -4; j <= 24; ++j) {
      const double d = (patch_point(shape, i / 20.0, j / 20.0) - p).squaredNorm();
      if (d < best) best = d, s = i / 20.0, t = j / 20.0;
    }
  const double e = 1e-6;
  for (int it = 0; it < 50; ++it) {
    const Vec3 r = patch_point(shape, s, t) - p;
    const Vec3 ds = (patch_point(shape, s + e, t) - patch_point(shape, s - e, t)) / (2 * e);
    const Vec3 dt = (patch_point(shape, s, t + e) - patch_point(shape, s, t - e)) / (2 * e);
    Eigen::Matrix2d a;
    a << ds.dot(ds), ds.dot(dt), ds.dot(dt), dt.dot(dt);
    const Eigen::Vector2d step = a.ldlt().solve(Eigen::Vector2d(-ds.dot(r), -dt.dot(r)));
    s += step(0);
    t += step(1);
    if (step.norm() < 1e-13) break;
  }
  return (patch_point(shape, s, t) - p).norm();
}
}  // namespace

double distance_to_patch(PatchShape shape, const Vec3& p) {
  switch (shape) {
    case PatchShape::folded_cylinder:
      return std::abs(std::hypot(p.x(), p.z()) - 1.0);
    case PatchShape::sphere_cap:
      return std::abs(p.norm() - 1.0);
    case PatchShape::torus:
      return std::abs(std::hypot(std::hypot(p.x(), p.y()) - 1.0, p.z()) - 0.4);
    case PatchShape::wave:
      return distance_to_wave(p, 0.15);
    case PatchShape::bowl:
      return std::abs(p.norm() - 1.0);
    case PatchShape::saddle:
      return distance_by_newton(shape, p);
    case PatchShape::helicoid:
      return distance_by_newton(shape, p);
    case PatchShape::cone: {
      // In the plane through the axis: the distance to the line rho = z / 2.
      const double rho = std::hypot(p.x(), p.y());
      return std::abs(rho - 0.5 * p.z()) * (2.0 / std::sqrt(5.0));
    }
  }
  return 0.0;
}

namespace {
Vec3 patch_normal(PatchShape shape, double s, double t) {
  const double e = 1e-6;
  const Vec3 ds = patch_point(shape, s + e, t) - patch_point(shape, s - e, t);
  const Vec3 dt = patch_point(shape, s, t + e) - patch_point(shape, s, t - e);
  return ds.cross(dt).normalized();
}
}  // namespace

Cloud noisy_patch(PatchShape shape, std::size_t n, double sigma, double margin, std::uint64_t seed) {
  Random rng(seed);
  Cloud c;
  c.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double s = rng.uniform(-margin, 1 + margin), t = rng.uniform(-margin, 1 + margin);
    const Vec3 p = patch_point(shape, s, t) + sigma * rng.normal() * patch_normal(shape, s, t);
    c.x[i] = p.x();
    c.y[i] = p.y();
    c.z[i] = p.z();
  }
  return c;
}

std::vector<Vec3> patch_outline(PatchShape shape, std::size_t per_side) {
  std::vector<Vec3> out;
  const double k = static_cast<double>(per_side);
  for (std::size_t i = 0; i < per_side; ++i) out.push_back(patch_point(shape, i / k, 0));
  for (std::size_t i = 0; i < per_side; ++i) out.push_back(patch_point(shape, 1, i / k));
  for (std::size_t i = 0; i < per_side; ++i) out.push_back(patch_point(shape, 1 - i / k, 1));
  for (std::size_t i = 0; i < per_side; ++i) out.push_back(patch_point(shape, 0, 1 - i / k));
  return out;
}

}  // namespace lsproj
