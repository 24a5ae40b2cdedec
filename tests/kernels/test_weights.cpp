#include "kernels/weights.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <utility>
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

TEST_CASE(
    "weighted_moments_at gives the bits of the weights then the moments (c0, c) and stores those weights, "
    "for every tail length") {
  std::vector<double> x, y, z;
  for (int i = 0; i < 37; ++i) {
    x.push_back(1e3 + std::sin(i * 1.7) * 3.0);
    y.push_back(-2e3 + std::cos(i * 0.9) * 2.0);
    z.push_back(std::sin(i * 0.3));
  }
  const double q[3] = {1e3 + 0.1, -2e3 - 0.2, 0.05};
  for (const WeightScale scale : {weight_scale(0.0, 1.5), weight_scale(400.0, 1.0)}) {
    for (std::size_t n = 0; n <= x.size(); ++n) {
      const std::span<const double> sx(x.data(), n), sy(y.data(), n), sz(z.data(), n);
      std::vector<double> a(n);
      inverse_quartic_weights(sx, sy, sz, q, scale, a);
      std::vector<double> stored(n, -1.0);
      const Moments two = weighted_moments(sx, sy, sz, a, q), one = weighted_moments_at(sx, sy, sz, q, scale),
                    with_store = weighted_moments_at(sx, sy, sz, q, scale, stored);
      CHECK(stored == a);  // the weights it stores are inverse_quartic_weights' bits
      CHECK((with_store.c0 == one.c0 && with_store.cx == one.cx && with_store.cy == one.cy &&
             with_store.cz == one.cz));
      CHECK(one.c0 == two.c0);
      CHECK(one.cx == two.cx);
      CHECK(one.cy == two.cy);
      CHECK(one.cz == two.cz);
      CHECK(one.alpha_max == 0.0);  // not computed
    }
  }
}

TEST_CASE("keep_at_least keeps ties, keeps order, and may write in place, on every instruction set") {
  const std::string before = kernel_isa();
  for (const auto& isa : kernel_isas()) {
    CAPTURE(isa);
    REQUIRE(use_kernel_isa(isa));
    std::vector<double> x = {0, 1, 2, 3, 4}, y = {0, 0, 0, 0, 0}, z = {5, 6, 7, 8, 9};
    std::vector<double> a = {0.5, 0.2, 0.5, 0.7, 0.1};
    std::vector<std::uint32_t> at = {40, 41, 42, 43, 44};
    CHECK(count_at_least(a, 0.5) == 3);
    REQUIRE(keep_at_least(x, y, z, a, at, 0.5, x, y, z, a, at) == 3);
    CHECK(x[0] == 0);
    CHECK(x[1] == 2);
    CHECK(x[2] == 3);
    CHECK(z[2] == 8);
    CHECK(a[2] == 0.7);
    CHECK(at[1] == 42);
    // Into outputs that hold exactly the kept entries (the direct evaluation's first shrink), from
    // 21 entries: whole batches on every instruction set, the last kept entry in the tail.
    std::vector<double> bx, ba;
    std::vector<double> want_x;
    std::vector<std::uint32_t> want_at;
    for (std::uint32_t i = 0; i < 21; ++i) {
      bx.push_back(100.0 + i);
      ba.push_back(i % 3 == 0 || i == 17 ? 0.9 : 0.1);
      if (ba.back() >= 0.35) want_x.push_back(bx.back()), want_at.push_back(i);
    }
    std::vector<double> ox(want_x.size()), oy(want_x.size()), oz(want_x.size()), oa(want_x.size());
    std::vector<std::uint32_t> oat(want_x.size());
    REQUIRE(keep_at_least(bx, bx, bx, ba, {}, 0.35, ox, oy, oz, oa, oat) == want_x.size());
    CHECK(ox == want_x);
    CHECK(oz == want_x);
    CHECK(oat == want_at);
    CHECK(oa == std::vector<double>(want_x.size(), 0.9));
  }
  REQUIRE(use_kernel_isa(before));
}

TEST_CASE(
    "keep_rows_in_range keeps lo <= key < hi in order, ties at lo, with positions, in place, on every "
    "instruction set") {
  // 45 entries: whole batches of 8 and a tail; ties at both limits, infinite limits.
  std::vector<double> key, values;
  std::vector<std::uint32_t> at;
  for (int i = 0; i < 45; ++i) {
    key.push_back(i % 5 == 0 ? 0.25 : i % 7 == 0 ? 0.5 : 0.013 * i);
    values.push_back(100.0 + i);
    at.push_back(static_cast<std::uint32_t>(1000 + 3 * i));
  }
  const double inf = std::numeric_limits<double>::infinity();
  const std::string before = kernel_isa();
  for (const auto& isa : kernel_isas()) {
    CAPTURE(isa);
    REQUIRE(use_kernel_isa(isa));
    for (const auto& [lo, hi] : {std::pair{0.25, 0.5}, std::pair{-inf, 0.3}, std::pair{0.25, inf}}) {
      for (std::size_t n : {std::size_t{0}, std::size_t{5}, std::size_t{8}, key.size()}) {
        CAPTURE(n);
        const std::span<const double> k(key.data(), n);
        std::vector<double> want_values, want_keys;
        std::vector<std::uint32_t> want_at, want_counted;
        for (std::size_t i = 0; i < n; ++i)
          if (key[i] >= lo && key[i] < hi) {
            want_values.push_back(values[i]);
            want_keys.push_back(key[i]);
            want_at.push_back(at[i]);
            want_counted.push_back(static_cast<std::uint32_t>(7 + i));
          }
        std::vector<double> out(n);
        out.resize(keep_in_range(k, lo, hi, std::span<const double>(values.data(), n), out));
        CHECK(out == want_values);
        std::vector<double> keys(n), more(n);
        std::vector<std::uint32_t> positions(n);
        const KeptColumn two[] = {{k, keys}, {std::span<const double>(values.data(), n), more}};
        const std::size_t kept =
            keep_rows_in_range(k, lo, hi, two, {std::span<const std::uint32_t>(at.data(), n), 0, positions});
        positions.resize(kept);
        keys.resize(kept);
        more.resize(kept);
        CHECK(positions == want_at);
        CHECK(keys == want_keys);
        CHECK(more == want_values);
        positions.assign(n, 0);
        keys.assign(n, 0.0);
        const KeptColumn one[] = {{k, keys}};
        positions.resize(keep_rows_in_range(k, lo, hi, one, {{}, 7, positions}));
        CHECK(positions == want_counted);
        // The key among the columns, kept in place with another column, the key not first.
        std::vector<double> key_in_place(key.begin(), key.begin() + static_cast<std::ptrdiff_t>(n));
        std::vector<double> values_in_place(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n));
        const KeptColumn both[] = {{values_in_place, values_in_place}, {key_in_place, key_in_place}};
        const std::size_t kept_in_place = keep_rows_in_range(key_in_place, lo, hi, both);
        key_in_place.resize(kept_in_place);
        values_in_place.resize(kept_in_place);
        CHECK(key_in_place == want_keys);
        CHECK(values_in_place == want_values);
        std::vector<double> in_place(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n));
        in_place.resize(keep_in_range(k, lo, hi, in_place, in_place));
        CHECK(in_place == want_values);
      }
    }
  }
  REQUIRE(use_kernel_isa(before));
}

TEST_CASE("nearest_entry finds the first of equal nearest points, on every instruction set") {
  // 37 points: whole batches of every width and a tail. The nearest distance occurs three times, in
  // different lanes of every width (indices 13, 22, 30) and never in lane 0 of the first batch.
  std::vector<double> x, y, z;
  for (int i = 0; i < 37; ++i) {
    const double r = 1.0 + 0.1 * ((i * 7) % 11);
    x.push_back(i == 13 ? 0.5 : i == 22 ? -0.5 : i == 30 ? 0.0 : r * std::cos(0.3 * i));
    y.push_back(i == 13 || i == 22 ? 0.0 : i == 30 ? 0.5 : r * std::sin(0.3 * i));
    z.push_back(0.0);
  }
  const double q[3] = {0.0, 0.0, 0.0};
  const auto scalar = [&](std::size_t n) {
    Nearest want{std::numeric_limits<double>::infinity(), n};
    for (std::size_t i = 0; i < n; ++i) {
      const double d2 = x[i] * x[i] + y[i] * y[i] + z[i] * z[i];
      if (d2 < want.d2) want = {d2, i};
    }
    return want;
  };
  const std::string before = kernel_isa();
  for (const auto& isa : kernel_isas()) {
    CAPTURE(isa);
    REQUIRE(use_kernel_isa(isa));
    for (std::size_t n : {std::size_t{1}, std::size_t{7}, std::size_t{16}, std::size_t{25}, x.size()}) {
      CAPTURE(n);
      const Nearest got = nearest_entry({x.data(), n}, {y.data(), n}, {z.data(), n}, q);
      const Nearest want = scalar(n);
      CHECK(got.index == want.index);
      CHECK(got.d2 == want.d2);
      CHECK(min_squared_distance({x.data(), n}, {y.data(), n}, {z.data(), n}, q) == want.d2);
    }
    CHECK(nearest_entry(x, y, z, q).index == 13);
    const Nearest none = nearest_entry({}, {}, {}, q);
    CHECK(none.index == 0);
    CHECK(std::isinf(none.d2));
    // Distances that overflow to +inf: the first entry.
    const std::vector<double> huge(20, 1e300);
    CHECK(nearest_entry(huge, huge, huge, q).index == 0);
  }
  REQUIRE(use_kernel_isa(before));
}

TEST_CASE("count_weights counts ties at its lower limit and not at its upper one, on every instruction set") {
  // 37 entries: whole batches of every width and a tail; ties at both limits.
  std::vector<double> a;
  for (int i = 0; i < 37; ++i) a.push_back(i % 5 == 0 ? 0.25 : i % 7 == 0 ? 0.5 : 0.03 * i);
  std::size_t lo = 0, hi = 0;
  for (const double v : a) {
    lo += v >= 0.25;
    hi += v > 0.5;
  }
  REQUIRE(lo > 0);
  REQUIRE(hi > 0);
  const std::string before = kernel_isa();
  for (const auto& isa : kernel_isas()) {
    CAPTURE(isa);
    REQUIRE(use_kernel_isa(isa));
    for (std::size_t n : {std::size_t{0}, std::size_t{3}, a.size()}) {
      const std::span<const double> part(a.data(), n);
      std::size_t want_lo = 0, want_hi = 0;
      for (const double v : part) {
        want_lo += v >= 0.25;
        want_hi += v > 0.5;
      }
      const WeightCounts c = count_weights(part, 0.25, 0.5);
      CHECK(c.at_least == want_lo);
      CHECK(c.above == want_hi);
      CHECK(count_at_least(part, 0.5) == static_cast<std::size_t>(std::count_if(
                                             part.begin(), part.end(), [](double v) { return v >= 0.5; })));
    }
  }
  REQUIRE(use_kernel_isa(before));
}

namespace {

// Third and fourth derivatives at t = 0 of alpha(x + t u) and of (alpha x)(x + t u) (its length),
// for alpha = 1 / (bias + s^2), s = |x + t u|^2: from the Taylor series of s, s^2 and 1 / (bias + s^2).
struct Derivatives {
  double w3, m3, w4, m4;
};
Derivatives derivatives(const double x[3], const double u[3], double bias) {
  const double a = x[0] * x[0] + x[1] * x[1] + x[2] * x[2], b = x[0] * u[0] + x[1] * u[1] + x[2] * u[2];
  const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  const double s[5] = {a, 2 * b, uu, 0.0, 0.0};
  double q[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < 5; ++i)
    for (int j = 0; i + j < 5; ++j) q[i + j] += s[i] * s[j];
  q[0] += bias;
  double p[5] = {1.0 / q[0], 0.0, 0.0, 0.0, 0.0};  // series of 1 / q
  for (int n = 1; n < 5; ++n) {
    double v = 0.0;
    for (int k = 1; k <= n; ++k) v += q[k] * p[n - k];
    p[n] = -v / q[0];
  }
  double moment3 = 0.0, moment4 = 0.0;  // t^n coefficient of (x + t u) / q is x p_n + u p_(n-1)
  for (int c = 0; c < 3; ++c) {
    moment3 += (x[c] * p[3] + u[c] * p[2]) * (x[c] * p[3] + u[c] * p[2]);
    moment4 += (x[c] * p[4] + u[c] * p[3]) * (x[c] * p[4] + u[c] * p[3]);
  }
  return {6.0 * std::abs(p[3]), 6.0 * std::sqrt(moment3), 24.0 * std::abs(p[4]), 24.0 * std::sqrt(moment4)};
}

}  // namespace

TEST_CASE(
    "the third- and fourth-derivative constants of the far-field remainders bound the kernel (rho^4 >= 10 "
    "bias)") {
  // The series against central differences, so the scan below measures the right thing.
  const double x0[3] = {2.1, -0.7, 0.4}, u0[3] = {0.6, 0.0, 0.8};
  auto along = [&](double t, int which) {
    const double y[3] = {x0[0] + t * u0[0], x0[1] + t * u0[1], x0[2] + t * u0[2]};
    const double s = y[0] * y[0] + y[1] * y[1] + y[2] * y[2], alpha = 1.0 / (1.0 + s * s);
    return which < 0 ? alpha : alpha * y[which];
  };
  const double e = 1e-3, e4 = 1e-2;
  auto fd3 = [&](int which) {
    return (along(2 * e, which) - 2 * along(e, which) + 2 * along(-e, which) - along(-2 * e, which)) /
           (2 * e * e * e);
  };
  auto fd4 = [&](int which) {
    return (along(2 * e4, which) - 4 * along(e4, which) + 6 * along(0.0, which) - 4 * along(-e4, which) +
            along(-2 * e4, which)) /
           (e4 * e4 * e4 * e4);
  };
  const Derivatives d0 = derivatives(x0, u0, 1.0);
  CHECK(d0.w3 == doctest::Approx(std::abs(fd3(-1))).epsilon(1e-4));
  CHECK(d0.m3 == doctest::Approx(std::hypot(fd3(0), fd3(1), fd3(2))).epsilon(1e-4));
  CHECK(d0.w4 == doctest::Approx(std::abs(fd4(-1))).epsilon(1e-3));
  CHECK(d0.m4 == doctest::Approx(std::hypot(fd4(0), fd4(1), fd4(2))).epsilon(1e-3));

  // By symmetry the values depend on |x| = rho and the angle between x and u only.
  for (const double bias : {1.0, 1e-2}) {
    double sup_w3 = 0.0, sup_m3 = 0.0, sup_w4 = 0.0, sup_m4 = 0.0;
    const double rho_min = std::pow(10.0 * bias, 0.25), rho_max = 1e6 * rho_min;
    for (int i = 0; i <= 2000; ++i) {
      const double rho = rho_min * std::pow(rho_max / rho_min, i / 2000.0);
      for (int j = 0; j <= 2000; ++j) {
        const double angle = M_PI * j / 2000.0, x[3] = {rho, 0.0, 0.0},
                     u[3] = {std::cos(angle), std::sin(angle), 0.0};
        const Derivatives d = derivatives(x, u, bias);
        sup_w3 = std::max(sup_w3, d.w3 * std::pow(rho, 7));
        sup_m3 = std::max(sup_m3, d.m3 * std::pow(rho, 6));
        sup_w4 = std::max(sup_w4, d.w4 * std::pow(rho, 8));
        sup_m4 = std::max(sup_m4, d.m4 * std::pow(rho, 7));
      }
    }
    MESSAGE("bias " << bias << ": sup rho^7 |D3 alpha| = " << sup_w3
                    << ", sup rho^6 |D3 alpha x| = " << sup_m3 << ", sup rho^8 |D4 alpha| = " << sup_w4
                    << ", sup rho^7 |D4 alpha x| = " << sup_m4);
    CHECK(sup_w3 <= kThirdDerivativeWeight);
    CHECK(sup_m3 <= kThirdDerivativeMoment);
    CHECK(sup_w4 <= kFourthDerivativeWeight);
    CHECK(sup_m4 <= kFourthDerivativeMoment);
    // Not loose by much: the suprema are the pure power's 120, 60, 840 and 360.
    CHECK(sup_w3 > 0.9 * kThirdDerivativeWeight);
    CHECK(sup_m3 > 0.9 * kThirdDerivativeMoment);
    CHECK(sup_w4 > 0.9 * kFourthDerivativeWeight);
    CHECK(sup_m4 > 0.9 * kFourthDerivativeMoment);
  }
}

namespace {

// Nine leaves of 0..40 points around anchors beyond the query's ball, padded to `length` entries,
// and a tenth reaching into the ball (left to the caller).
struct SingleLayout {
  std::vector<float> x, y, z;
  std::vector<SingleLeaf> leaves;
};
SingleLayout single_layout(std::size_t length) {
  SingleLayout s;
  for (std::uint32_t l = 0; l < 10; ++l) {
    const std::size_t count = (l * 13) % 41;
    SingleLeaf leaf{};
    const double anchor[3] = {l == 9 ? 0.25 : 1.5 + 0.5 * l, l == 9 ? 0.0 : -2.0, l == 9 ? 0.0 : 0.25 * l};
    for (int a = 0; a < 3; ++a) {
      leaf.anchor[a] = anchor[a];
      leaf.lo[a] = anchor[a] - 0.5;
      leaf.hi[a] = anchor[a] + 0.5;
    }
    leaf.extent2 = 0.75;
    leaf.begin = static_cast<std::uint32_t>(s.x.size());
    leaf.node = 100 + l;
    s.leaves.push_back(leaf);
    for (std::size_t k = 0; k < length; ++k) {
      const bool point = k < count;
      s.x.push_back(point ? std::sin(static_cast<float>(k * 7 + l)) * 0.5f : kSinglePad);
      s.y.push_back(point ? std::cos(static_cast<float>(k * 3 + l)) * 0.5f : kSinglePad);
      s.z.push_back(point ? std::sin(static_cast<float>(k + 2 * l)) * 0.1f : kSinglePad);
    }
  }
  return s;
}

bool same_moments(const Moments& a, const Moments& b) {
  return a.c0 == b.c0 && a.cx == b.cx && a.cy == b.cy && a.cz == b.cz && a.alpha_max == b.alpha_max;
}

}  // namespace

TEST_CASE(
    "single_moments: padding adds nothing, sums match the exact ones within the bound, every set gives the "
    "same bits") {
  const SingleLayout s48 = single_layout(48), s64 = single_layout(64);
  const std::string before = kernel_isa();
  REQUIRE(use_kernel_isa("baseline"));
  const SingleQuery query{{0.0, 0.0, 0.0}, 0.5, WeightScale{0.7, 1.0}, 1.0, 0.7f, 1.0f};
  std::vector<std::uint32_t> summed(10), others(10);
  const SingleResult base = single_moments(s48.x, s48.y, s48.z, 48, s48.leaves, query, summed, others);
  REQUIRE(base.summed == 9);
  REQUIRE(base.others == 1);
  CHECK(others[0] == 109);
  CHECK(summed[8] == 108);
  CHECK(same_moments(base.m, single_moments(s64.x, s64.y, s64.z, 64, s64.leaves, query, summed, others).m));
  // Long double sums of the exact weights at the exact offsets (anchors and offsets are floats here).
  long double c0 = 0.0L, c[3] = {0.0L, 0.0L, 0.0L};
  for (std::size_t l = 0; l < 9; ++l) {
    const SingleLeaf& leaf = s48.leaves[l];
    for (std::size_t k = leaf.begin; k < leaf.begin + 48 && s48.x[k] != kSinglePad; ++k) {
      const long double d[3] = {s48.x[k] + static_cast<long double>(leaf.anchor[0]),
                                s48.y[k] + static_cast<long double>(leaf.anchor[1]),
                                s48.z[k] + static_cast<long double>(leaf.anchor[2])};
      const long double u = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) *
                            static_cast<long double>(query.inv_r2),
                        w = 1.0L / (1.0L + u * u);
      c0 += w;
      for (int a = 0; a < 3; ++a) c[a] += w * d[a];
    }
  }
  const SingleBound b = single_moments_bound(48, base.summed, std::sqrt(base.ratio2));
  CHECK(base.ratio2 == doctest::Approx(0.75 / 3.25));  // the nearest summed box: (1, -1.5, 0) from q
  CHECK(std::abs(static_cast<double>(c0) - base.m.c0) <= base.m.c0 * b.c0_rel);
  CHECK(std::abs(static_cast<double>(c0) - base.m.c0) >
        1e-3 * base.m.c0 * b.c0_rel);  // float, not double, sums
  const double cs[3] = {base.m.cx, base.m.cy, base.m.cz};
  const double reach = std::sqrt(base.reach[0] * base.reach[0] + base.reach[1] * base.reach[1] +
                                 base.reach[2] * base.reach[2]);
  CHECK(base.reach[0] == 6.0);
  for (int a = 0; a < 3; ++a)
    CHECK(std::abs(static_cast<double>(c[a]) - cs[a]) <=
          base.m.c0 * (1 + b.c0_rel) * (b.moment_rel * base.reach[a] + b.position * reach));
  for (const auto& isa : kernel_isas()) {
    CAPTURE(isa);
    REQUIRE(use_kernel_isa(isa));
    CHECK(same_moments(single_moments(s48.x, s48.y, s48.z, 48, s48.leaves, query, summed, others).m, base.m));
    CHECK(same_moments(single_moments(s64.x, s64.y, s64.z, 64, s64.leaves, query, summed, others).m, base.m));
  }
  REQUIRE(use_kernel_isa(before));
}

TEST_CASE("every instruction set this CPU runs gives the baseline's bits") {
  const auto isas = kernel_isas();
  if (!lsproj::test::runs_here(isas.size() >= 2, "only the baseline instruction set runs on this CPU"))
    return;
  CHECK(isas.back() == "baseline");
  const std::string before = kernel_isa();
  std::vector<double> x, y, z;
  for (int i = 0; i < 75; ++i) {
    x.push_back(5e5 + std::sin(i * 2.3) * 40.0);
    y.push_back(std::cos(i * 1.1) * 30.0);
    z.push_back(std::sin(i * 0.7) * std::cos(i * 0.2));
  }
  const double q[3] = {5e5 + 1.5, -0.25, 0.125};
  struct Result {
    double min2;
    std::vector<double> alpha, stored;
    Moments given, at, at_stored;
  };
  auto run = [&](std::size_t n, WeightScale scale) {
    const std::span<const double> sx(x.data(), n), sy(y.data(), n), sz(z.data(), n);
    Result r;
    r.min2 = min_squared_distance(sx, sy, sz, q);
    r.alpha.resize(n);
    inverse_quartic_weights(sx, sy, sz, q, scale, r.alpha);
    r.given = weighted_moments(sx, sy, sz, r.alpha, q);
    r.at = weighted_moments_at(sx, sy, sz, q, scale);
    r.stored.assign(n, -1.0);
    r.at_stored = weighted_moments_at(sx, sy, sz, q, scale, r.stored);
    return r;
  };
  auto same = [](const Moments& a, const Moments& b) {
    return a.c0 == b.c0 && a.cx == b.cx && a.cy == b.cy && a.cz == b.cz && a.alpha_max == b.alpha_max;
  };
  for (const WeightScale scale : {weight_scale(0.0, 3.0), weight_scale(2500.0, 1.0)}) {
    for (std::size_t n = 0; n <= x.size(); ++n) {
      REQUIRE(use_kernel_isa("baseline"));
      const Result base = run(n, scale);
      for (const auto& isa : isas) {
        CAPTURE(isa);
        CAPTURE(n);
        REQUIRE(use_kernel_isa(isa));
        const Result r = run(n, scale);
        CHECK(r.min2 == base.min2);
        CHECK(r.alpha == base.alpha);
        CHECK(same(r.given, base.given));
        CHECK(same(r.at, base.at));
        CHECK(same(r.at_stored, base.at));
        CHECK(r.stored == base.alpha);
      }
    }
  }
  CHECK_FALSE(use_kernel_isa("no-such-set"));
  REQUIRE(use_kernel_isa(before));
  MESSAGE("instruction sets compared: " << isas.size() << ", in use: " << std::string(kernel_isa()));
}
