#include "kernels/fit_sums.hpp"
#include "kernels/weights.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace lsproj::kernels;

namespace {

struct Points {
  std::vector<double> dx, dy, dz, alpha;
  FitPoints first(std::size_t n) const {
    return {{dx.data(), n}, {dy.data(), n}, {dz.data(), n}, {alpha.data(), n}};
  }
};

Points some_points(std::size_t n) {
  Points p;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    p.dx.push_back(std::sin(t * 2.3) * 4.0);
    p.dy.push_back(std::cos(t * 1.1) * 3.0 - 0.5);
    p.dz.push_back(std::sin(t * 0.7) * std::cos(t * 0.2));
    p.alpha.push_back(1.0 / (1.0 + t * 0.01));
  }
  return p;
}

// Float normals (every seventh zero: none) and positions into them, out of order as a set's are.
struct Normals {
  std::vector<float> x, y, z;
  std::vector<std::uint32_t> at;
};
Normals some_normals(std::size_t n) {
  Normals c;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i), a = std::sin(t * 0.9) * 0.8, b = std::cos(t * 1.7) * 2.0;
    const bool none = i % 7 == 3;
    c.x.push_back(none ? 0.0f : static_cast<float>(std::sin(a) * std::cos(b)));
    c.y.push_back(none ? 0.0f : static_cast<float>(std::sin(a) * std::sin(b)));
    c.z.push_back(none ? 0.0f : static_cast<float>(std::cos(a)));
    c.at.push_back(static_cast<std::uint32_t>((i * 37 + 11) % n));
  }
  return c;
}
constexpr double kNormal[3] = {0.0, 0.6, 0.8};

// The sums written out plainly, in long double: the kernels' lanes reassociate them.
struct Reference {
  long double set[6] = {}, spread[6] = {}, s[15] = {}, t[6] = {}, extent = 0, r2 = 0;
};
Reference reference(const Points& p, std::size_t n, const double centre[3], double scale,
                    const double axes[9]) {
  Reference r;
  for (std::size_t i = 0; i < n; ++i) {
    const long double a = p.alpha[i], d[3] = {p.dx[i], p.dy[i], p.dz[i]};
    r.set[0] += a;
    r.set[1] += a * a;
    for (int k = 0; k < 3; ++k) r.set[2 + k] += a * d[k];
    r.extent = std::max({r.extent, std::fabs(d[0]), std::fabs(d[1]), std::fabs(d[2])});
    long double e[3], f[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) e[k] = (d[k] - centre[k]) * scale;
    const int pairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    for (int k = 0; k < 6; ++k) r.spread[k] += a * e[pairs[k][0]] * e[pairs[k][1]];
    for (int row = 0; row < 3; ++row)
      for (int k = 0; k < 3; ++k) f[row] += e[k] * axes[3 * row + k];
    const long double x = f[0], y = f[1], z = f[2];
    const long double mono[15] = {1,
                                  x,
                                  y,
                                  x * x,
                                  x * y,
                                  y * y,
                                  x * x * x,
                                  x * x * y,
                                  x * y * y,
                                  y * y * y,
                                  x * x * x * x,
                                  x * x * x * y,
                                  x * x * y * y,
                                  x * y * y * y,
                                  y * y * y * y};
    for (int k = 0; k < 15; ++k) r.s[k] += a * mono[k];
    for (int k = 0; k < 6; ++k) r.t[k] += a * z * mono[k];
    r.r2 = std::max(r.r2, x * x + y * y);
  }
  return r;
}

bool near(double got, long double want, long double magnitude) {
  return std::fabs(static_cast<long double>(got) - want) <= 1e-13L * (magnitude + 1e-300L);
}

}  // namespace

TEST_CASE("fit sums: the plain sums, for every length around the lanes") {
  const Points p = some_points(40);
  const double centre[3] = {0.25, -0.5, 0.125}, scale = 0.3;
  const double c = std::cos(0.4), s = std::sin(0.4);
  const double axes[9] = {c, s, 0, -s, c, 0, 0, 0, 1};
  for (std::size_t n = 0; n <= p.alpha.size(); ++n) {
    CAPTURE(n);
    const Reference r = reference(p, n, centre, scale, axes);
    const SetSums set = set_sums(p.first(n));
    CHECK(near(set.c0, r.set[0], r.set[0]));
    CHECK(near(set.a2, r.set[1], r.set[1]));
    for (int k = 0; k < 3; ++k) CHECK(near(set.c[k], r.set[2 + k], 4 * r.set[0]));
    CHECK(set.extent == static_cast<double>(r.extent));
    const SpreadSums spread = spread_sums(p.first(n), centre, scale);
    for (int k = 0; k < 6; ++k) CHECK(near(spread.m[k], r.spread[k], 8 * r.set[0]));
    const HeightSums h = height_sums(p.first(n), centre, scale, axes);
    for (int k = 0; k < 15; ++k) CHECK(near(h.s[k], r.s[k], 10 * r.set[0]));
    for (int k = 0; k < 6; ++k) CHECK(near(h.t[k], r.t[k], 10 * r.set[0]));
    CHECK(near(h.r2, r.r2, r.r2));
  }
}

TEST_CASE("fit sums: every instruction set this CPU runs gives the baseline's bits") {
  const auto isas = kernel_isas();
  if (!lsproj::test::runs_here(isas.size() >= 2, "only the baseline instruction set runs on this CPU"))
    return;
  const std::string before = kernel_isa();
  const Points p = some_points(75);
  const double centre[3] = {1e-3, 2.5, -0.75}, scale = 7.0;
  const double axes[9] = {0.6, 0.8, 0, 0, 0, 1, 0.8, -0.6, 0};
  const auto bits = [&](std::size_t n) {
    std::vector<double> v;
    const SetSums set = set_sums(p.first(n));
    v.insert(v.end(), {set.c0, set.a2, set.c[0], set.c[1], set.c[2], set.extent});
    const SpreadSums spread = spread_sums(p.first(n), centre, scale);
    v.insert(v.end(), spread.m, spread.m + 6);
    const HeightSums h = height_sums(p.first(n), centre, scale, axes);
    v.insert(v.end(), h.s, h.s + 15);
    v.insert(v.end(), h.t, h.t + 6);
    v.push_back(h.r2);
    const BallScatter b = ball_scatter(p.first(n).dx, p.first(n).dy, p.first(n).dz, centre, 3.0);
    v.insert(v.end(), {b.count, b.w});
    v.insert(v.end(), b.s, b.s + 3);
    v.insert(v.end(), b.ss, b.ss + 6);
    const Normals normals = some_normals(p.alpha.size());
    std::vector<double> factors(n);
    normal_factors(normals.x, normals.y, normals.z, {normals.at.data(), n}, kNormal, 3.0, factors);
    v.insert(v.end(), factors.begin(), factors.end());
    return v;
  };
  for (std::size_t n = 0; n <= p.alpha.size(); ++n) {
    REQUIRE(use_kernel_isa("baseline"));
    const std::vector<double> base = bits(n);
    for (const auto& isa : isas) {
      CAPTURE(isa);
      CAPTURE(n);
      REQUIRE(use_kernel_isa(isa));
      CHECK(bits(n) == base);
    }
  }
  REQUIRE(use_kernel_isa(before));
}

TEST_CASE("ball scatter: the points within the radius, with their weights, as written out plainly") {
  const Points p = some_points(203);
  const double centre[3] = {0.5, -0.25, 0.1}, r = 2.5;
  const BallScatter b = ball_scatter(p.dx, p.dy, p.dz, centre, r);
  long double count = 0, w = 0, s[3] = {}, ss[6] = {};
  for (std::size_t i = 0; i < p.dx.size(); ++i) {
    const long double e[3] = {p.dx[i] - centre[0], p.dy[i] - centre[1], p.dz[i] - centre[2]};
    const long double d2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    if (!(d2 < r * r)) continue;
    const long double u = 1 - d2 / (r * r), a = u * u;
    count += 1;
    w += a;
    for (int k = 0; k < 3; ++k) s[k] += a * e[k];
    const int pairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    for (int k = 0; k < 6; ++k) ss[k] += a * e[pairs[k][0]] * e[pairs[k][1]];
  }
  REQUIRE(count > 20);
  REQUIRE(count < 203);
  CHECK(b.count == static_cast<double>(count));
  CHECK(b.w == doctest::Approx(static_cast<double>(w)).epsilon(1e-12));
  for (int k = 0; k < 3; ++k) CHECK(b.s[k] == doctest::Approx(static_cast<double>(s[k])).epsilon(1e-12));
  for (int k = 0; k < 6; ++k) CHECK(b.ss[k] == doctest::Approx(static_cast<double>(ss[k])).epsilon(1e-12));
}

TEST_CASE("normal factors: 1 / (1 + u + u^2 / 2 + u^3 / 6) of the normal's turn, 1 without one") {
  for (const std::size_t n : {0, 1, 5, 8, 13, 64, 203}) {
    CAPTURE(n);
    const Normals c = some_normals(std::max<std::size_t>(n, 1));
    const double inv_width = 1.0 / (1.0 - std::cos(20.0 * std::acos(-1.0) / 180.0));
    std::vector<double> factors(n, -1.0);
    normal_factors(c.x, c.y, c.z, {c.at.data(), n}, kNormal, inv_width, factors);
    std::size_t none = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t k = c.at[i];
      const long double dot = static_cast<long double>(c.x[k]) * kNormal[0] +
                              static_cast<long double>(c.y[k]) * kNormal[1] +
                              static_cast<long double>(c.z[k]) * kNormal[2];
      if (c.x[k] == 0.0f && c.y[k] == 0.0f && c.z[k] == 0.0f) {
        ++none;
        CHECK(factors[i] == 1.0);
        continue;
      }
      const long double turn = (1 - std::fabs(dot)) * inv_width, u = turn * turn;
      const long double expected = 1 / (1 + u + u * u / 2 + u * u * u / 6);
      CHECK(factors[i] == doctest::Approx(static_cast<double>(expected)).epsilon(1e-14));
      CHECK(factors[i] > 0.0);
      CHECK(factors[i] <= 1.0);
    }
    if (n >= 64) CHECK(none > 0);
  }
}
