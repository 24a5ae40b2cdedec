#include "kernels/weights.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace lsproj::kernels;

TEST_CASE("weights are 1 / (1 + (d/h)^4) when the query is within h of the cloud") {
  const std::vector<double> x = {0.0, 1.0, 0.0, 3.0}, y = {0.0, 0.0, 2.0, 4.0}, z = {0.0, 0.0, 0.0, 0.0};
  const double q[3] = {0.0, 0.0, 0.0};
  std::vector<double> a(4);
  const double h = 2.0;
  const auto s = weight_scale(min_squared_distance(x, y, z, q), h);
  CHECK(s.bias == 1.0);
  inverse_quartic_weights(x, y, z, q, s, a);
  for (int i = 0; i < 4; ++i) {
    const double d = std::hypot(x[i], y[i]) / h;
    CHECK(a[i] == doctest::Approx(1.0 / (1.0 + std::pow(d, 4))).epsilon(1e-15));
  }
  CHECK(a[0] == 1.0);
  CHECK(a[1] == doctest::Approx(1.0 / (1.0 + 1.0 / 16.0)));
}

TEST_CASE("far queries: scaled weights keep the ratios of Eq. 15 and never underflow") {
  const std::vector<double> x = {10.0, 20.0, 40.0}, y = {0.0, 0.0, 0.0}, z = {0.0, 0.0, 0.0};
  const double q[3] = {0.0, 0.0, 0.0};
  std::vector<double> a(3);
  const double h = 1.0;
  const auto s = weight_scale(min_squared_distance(x, y, z, q), h);
  CHECK(s.bias < 1.0);
  inverse_quartic_weights(x, y, z, q, s, a);
  auto plain = [&](double d) { return 1.0 / (1.0 + std::pow(d / h, 4)); };
  CHECK(a[1] / a[0] == doctest::Approx(plain(20) / plain(10)).epsilon(1e-14));
  CHECK(a[2] / a[0] == doctest::Approx(plain(40) / plain(10)).epsilon(1e-14));

  // 1e100 away: the plain formula gives 0 for every point; the scaled one keeps them comparable.
  const std::vector<double> fx = {1e100, 2e100}, fy = {0.0, 0.0}, fz = {0.0, 0.0};
  std::vector<double> fa(2);
  inverse_quartic_weights(fx, fy, fz, q, weight_scale(min_squared_distance(fx, fy, fz, q), h), fa);
  CHECK(fa[0] > 0.0);
  CHECK(fa[1] / fa[0] == doctest::Approx(1.0 / 16.0));
}

TEST_CASE("moments are taken relative to the query and summed in order") {
  const std::vector<double> x = {1e6 + 1.0, 1e6 - 1.0}, y = {5.0, 5.0}, z = {0.0, 2.0};
  const std::vector<double> a = {0.25, 0.75};
  const double q[3] = {1e6, 5.0, 0.0};
  const auto m = weighted_moments(x, y, z, a, q);
  CHECK(m.c0 == 1.0);
  CHECK(m.cx == doctest::Approx(0.25 - 0.75));
  CHECK(m.cy == 0.0);
  CHECK(m.cz == doctest::Approx(1.5));
  CHECK(m.alpha_max == 0.75);
}

TEST_CASE("keep_at_least keeps ties, keeps order, and may write in place") {
  std::vector<double> x = {0, 1, 2, 3, 4}, y = {0, 0, 0, 0, 0}, z = {5, 6, 7, 8, 9};
  std::vector<double> a = {0.5, 0.2, 0.5, 0.7, 0.1};
  CHECK(count_at_least(a, 0.5) == 3);
  const auto k = keep_at_least(x, y, z, a, 0.5, x, y, z, a);
  REQUIRE(k == 3);
  CHECK(x[0] == 0);
  CHECK(x[1] == 2);
  CHECK(x[2] == 3);
  CHECK(z[2] == 8);
  CHECK(a[2] == 0.7);
}
