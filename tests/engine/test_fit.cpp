// The quadric fit on a working set (engine/fit.hpp) and the noise-adaptive defaults
// (engine/auto_params.hpp).
#include "engine/auto_params.hpp"
#include "engine/fit.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

using namespace lsproj;

namespace {

// A working set as the evaluations hand it over: offsets from q and weights.
struct Set {
  std::vector<double> dx, dy, dz, alpha;
  std::vector<std::uint32_t> at;  // the points' positions among the normals, where there are any
  void add(const Vec3& p, const Vec3& q, double a) {
    dx.push_back(p.x() - q.x());
    dy.push_back(p.y() - q.y());
    dz.push_back(p.z() - q.z());
    alpha.push_back(a);
  }
  FitSet view() const { return {dx, dy, dz, alpha, at}; }
};

// z = 0.3 x^2 - 0.2 x y + 0.5 y^2 + 0.02 in a frame `pose` maps to the world. Sampled on a grid
// symmetric about the frame's axis with equal weights, the set's PCA frame is that frame, where
// the surface is a height quadric exactly: the fit must reproduce it.
struct KnownQuadric {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  double height(double x, double y) const { return 0.3 * x * x - 0.2 * x * y + 0.5 * y * y + 0.02; }
  Vec3 at(double x, double y) const { return pose * Vec3(x, y, height(x, y)); }
  // The implicit residual of a world point: z - height(x, y) in the frame.
  double residual(const Vec3& p) const {
    const Vec3 l = pose.inverse() * p;
    return l.z() - height(l.x(), l.y());
  }
};

Set sample_quadric(const KnownQuadric& s, const Vec3& q, double radius, int n) {
  Set set;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j) set.add(s.at(radius * i / n, 0.8 * radius * j / n), q, 1.0);
  return set;
}

Vec3 weighted_mean(const Set& s, const Vec3& q) {
  Vec3 c = Vec3::Zero();
  double c0 = 0;
  for (std::size_t i = 0; i < s.alpha.size(); ++i) {
    c += s.alpha[i] * Vec3(s.dx[i], s.dy[i], s.dz[i]);
    c0 += s.alpha[i];
  }
  return q + c / c0;
}

SurfaceProjection fit(const Set& s, const Vec3& q, const Vec3* dir = nullptr) {
  return project_onto_quadric(s.view(), q, dir, weighted_mean(s, q));
}

// A noisy patch of z = `height`(x, y) around the origin, weighed for the query q at scale h.
template <class Height>
Set noisy_patch(const Height& height, const Vec3& q, double h, double sigma, std::uint64_t seed) {
  Random rng(seed);
  Set set;
  for (int i = 0; i < 600; ++i) {
    const double x = rng.uniform(-1, 1), y = rng.uniform(-1, 1);
    const Vec3 p(x, y, height(x, y) + sigma * rng.normal());
    const double d = (p - q).norm() / h;
    set.add(p, q, 1.0 / (1.0 + d * d * d * d));
  }
  return set;
}

SurfaceProjection per_point(const Set& s, const Vec3& q, const FitScales& scales) {
  std::vector<double> weights;
  return project_per_point_scale(s.view(), q, nullptr, weighted_mean(s, q), scales, weights);
}

}  // namespace

TEST_CASE("quadric fit: points of a known quadric project onto it, at the closest point, in any pose") {
  KnownQuadric s;
  s.pose = Eigen::Translation3d(5.0, -3.0, 2.0) * Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized());
  for (const double lift : {0.0, 0.05, -0.2, 0.4}) {
    const Vec3 q = s.pose * Vec3(0.1, -0.15, s.height(0.1, -0.15) + lift);
    const Set set = sample_quadric(s, q, 1.0, 7);
    const SurfaceProjection p = fit(set, q);
    CHECK(p.surface == FittedSurface::quadric);
    CHECK(std::abs(s.residual(p.point)) < 1e-10);
    // Closest point: q - p* lies along the surface normal there.
    CHECK((p.point - q).cross(p.normal).norm() < 1e-9);
    CHECK(std::abs(p.normal.norm() - 1.0) < 1e-12);
    CHECK((p.point - (q + p.t * p.normal)).norm() < 1e-10);
    CHECK(p.t >= 0.0);
  }
}

TEST_CASE("quadric fit: directed projection meets the quadric along the direction") {
  KnownQuadric s;
  s.pose = Eigen::Translation3d(0.0, 1.0, -1.0) * Eigen::AngleAxisd(-0.4, Vec3(0, 1, 1).normalized());
  const Vec3 q = s.pose * Vec3(0.0, 0.1, 0.3);
  const Set set = sample_quadric(s, q, 1.0, 8);
  const Vec3 dir = (s.pose.linear() * Vec3(0.2, -0.1, -1.0)).normalized();
  const SurfaceProjection p = fit(set, q, &dir);
  CHECK(p.surface == FittedSurface::quadric);
  CHECK(std::abs(s.residual(p.point)) < 1e-10);
  CHECK(((p.point - q) - p.t * dir).norm() < 1e-12);
  CHECK(p.normal == dir);
  // A line parallel to the patch misses it: the plane cannot be met either, so the mean's DP.
  const Vec3 along = s.pose.linear() * Vec3(1, 0, 0);
  const Vec3 far = s.pose * Vec3(0.0, 0.0, 0.9);
  const SurfaceProjection miss = fit(sample_quadric(s, far, 1.0, 8), far, &along);
  CHECK(miss.surface != FittedSurface::quadric);
  CHECK(miss.point.allFinite());
}

TEST_CASE("quadric fit: invariant under rigid motions and uniform scaling (x1000, x2^-10, x1e-200, x1e200)") {
  Random rng(5);
  Set base;
  const Vec3 q(0.01, -0.02, 0.03);
  for (int i = 0; i < 150; ++i) {
    const double x = rng.uniform(-1, 1), y = rng.uniform(-1, 1);
    const Vec3 p(x, y, 0.4 * x * x - 0.1 * y * y + 0.02 * rng.normal());
    const double d = (p - q).norm();
    base.add(p, q, 1.0 / (1.0 + d * d * d * d));
  }
  const SurfaceProjection ref = fit(base, q);
  REQUIRE(ref.surface == FittedSurface::quadric);
  const Eigen::Isometry3d motion =
      Eigen::Translation3d(1e3, -2e3, 5e2) * Eigen::AngleAxisd(2.1, Vec3(-1, 0.5, 2).normalized());
  for (const double scale : {1.0, 1000.0, std::ldexp(1.0, -10), 1e-200, 1e200}) {
    Set moved;
    const Vec3 mq = scale * (motion * q);
    for (std::size_t i = 0; i < base.alpha.size(); ++i) {
      const Vec3 p = q + Vec3(base.dx[i], base.dy[i], base.dz[i]);
      moved.add(scale * (motion * p), mq, base.alpha[i]);
    }
    const SurfaceProjection got = fit(moved, mq);
    const Vec3 expect = scale * (motion * ref.point);
    CHECK(got.surface == FittedSurface::quadric);
    CHECK(((got.point - expect) / scale).norm() < 1e-12 * 4e3);  // divided first: 1e200 squared overflows
    CHECK((got.normal - motion.linear() * ref.normal).norm() < 1e-9);
    CHECK(std::abs(got.t / scale - ref.t) < 1e-12 * 4e3);
  }
}

TEST_CASE("quadric fit: degenerate sets give the plane or the mean, never NaN") {
  const Vec3 q(0.5, 0.5, 0.1);
  auto check_finite = [](const SurfaceProjection& p) {
    CHECK(p.point.allFinite());
    CHECK(p.normal.allFinite());
    CHECK(std::isfinite(p.t));
  };
  Set one;
  one.add(Vec3(0.5, 0.5, 0.0), q, 1.0);
  auto r = fit(one, q);
  CHECK(r.surface == FittedSurface::mean);
  CHECK((r.point - Vec3(0.5, 0.5, 0.0)).norm() < 1e-15);
  check_finite(r);

  Set dups;  // one point 40 times, and 40 points on a line
  Set line;
  for (int i = 0; i < 40; ++i) {
    dups.add(Vec3(1, 2, 3), q, 0.5);
    line.add(Vec3(0.1 * i, 0.05 * i, 0.0), q, 1.0);
  }
  check_finite(r = fit(dups, q));
  CHECK(r.surface == FittedSurface::mean);
  check_finite(r = fit(line, q));
  CHECK(r.surface == FittedSurface::mean);

  Set ring, few;  // a ring of points determines no quadric; 6 points are too few effective points
  for (int i = 0; i < 64; ++i)
    ring.add(Vec3(std::cos(i * 0.0981747704), std::sin(i * 0.0981747704), 0.2), Vec3(0.1, 0, 0.25), 1.0);
  for (int i = 0; i < 6; ++i) few.add(Vec3(i % 3, i / 3, 0.01 * i), q, 1.0);
  check_finite(r = fit(ring, Vec3(0.1, 0, 0.25)));
  CHECK(r.surface == FittedSurface::plane);
  CHECK(std::abs(r.point.z() - 0.2) < 1e-12);
  check_finite(r = fit(few, q));
  CHECK(r.surface == FittedSurface::plane);

  Set flat;  // a 2-D cloud with the query in its plane keeps the mean
  for (int i = 0; i < 100; ++i) flat.add(Vec3(i % 10, i / 10, 0.0), Vec3(4.2, 4.7, 0.0), 1.0);
  check_finite(r = fit(flat, Vec3(4.2, 4.7, 0.0)));
  CHECK(r.surface == FittedSurface::mean);

  Set zero;  // weights underflowed to 0
  for (int i = 0; i < 30; ++i) zero.add(Vec3(i, i * i, 1), q, 0.0);
  r = project_onto_quadric(zero.view(), q, nullptr, q);
  check_finite(r);
  CHECK(r.surface == FittedSurface::mean);
}

TEST_CASE("quadric fit: its residual variance estimates the noise's") {
  const Vec3 q(0.0, 0.0, 0.05);
  for (const double sigma : {0.001, 0.01, 0.03}) {
    double sum = 0.0;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      const Set set =
          noisy_patch([](double x, double y) { return 0.3 * x * x - 0.2 * x * y; }, q, 0.5, sigma, seed);
      const SurfaceProjection r = fit(set, q);
      REQUIRE(r.surface == FittedSurface::quadric);
      sum += r.residual;
    }
    MESSAGE("sigma " << sigma << ": mean residual variance / sigma^2 = " << sum / 20 / (sigma * sigma));
    CHECK(sum / 20 == doctest::Approx(sigma * sigma).epsilon(0.15));
  }
}

TEST_CASE(
    "per-point scale: a smooth patch keeps its one fit, a crease takes a smaller scale, nearer the crease") {
  const Vec3 q(0.0, 0.0, 0.2);
  const double h = 0.6, sigma = 0.002;
  const auto smooth = [](double x, double y) { return 0.2 * x * x + 0.1 * y * y; };
  const auto crease = [](double x, double) { return 0.5 * std::abs(x); };
  const Set flat = noisy_patch(smooth, q, h, sigma, 3), sharp = noisy_patch(crease, q, h, sigma, 3);
  const FitScales scales{3, h, sigma * sigma};
  // Where the quadric explains the residuals, the result is the one fit's, bit for bit.
  const SurfaceProjection one = fit(flat, q), chosen = per_point(flat, q, scales);
  CHECK(chosen.point == one.point);
  CHECK(chosen.normal == one.normal);
  // On the crease (the surface's height at q's foot is 0) the smaller scales come nearer to it.
  const SurfaceProjection wide = fit(sharp, q), narrow = per_point(sharp, q, scales);
  REQUIRE(narrow.surface == FittedSurface::quadric);
  MESSAGE("crease: one scale " << wide.point.z() << ", chosen " << narrow.point.z());
  CHECK(narrow.residual < wide.residual);
  CHECK(std::abs(narrow.point.z()) < 0.85 * std::abs(wide.point.z()));
  // A single scale, or no reference, is the one fit.
  CHECK(per_point(sharp, q, FitScales{1, h, sigma * sigma}).point == wide.point);
  CHECK(per_point(sharp, q, FitScales{3, h, 1e9}).point == wide.point);
  // Invariant under uniform scaling: the set, h and the reference (a variance) scale together.
  for (const double k : {1000.0, std::ldexp(1.0, -10)}) {
    Set scaled;
    for (std::size_t i = 0; i < sharp.alpha.size(); ++i)
      scaled.add(k * (q + Vec3(sharp.dx[i], sharp.dy[i], sharp.dz[i])), k * q, sharp.alpha[i]);
    const SurfaceProjection r = per_point(scaled, k * q, FitScales{3, k * h, k * k * sigma * sigma});
    CHECK((r.point / k - narrow.point).norm() < 1e-12);
  }
  // Too few points for the smaller scales' quadrics: the last one that had enough, never NaN.
  Set few;
  for (int i = 0; i < 30; ++i)
    few.add(Vec3(0.1 * (i % 6), 0.1 * (i / 6), 0.05 * std::abs(i % 6 - 2.5)), q, 1.0);
  const SurfaceProjection r = per_point(few, q, FitScales{8, 0.3, 1e-12});
  CHECK(r.point.allFinite());
  CHECK(r.normal.allFinite());
}

// The set's entries within the core-th smallest squared distance from q, in the set's order.
Set nearest_of(const Set& s, std::size_t core) {
  std::vector<double> d2;
  for (std::size_t i = 0; i < s.alpha.size(); ++i)
    d2.push_back(s.dx[i] * s.dx[i] + s.dy[i] * s.dy[i] + s.dz[i] * s.dz[i]);
  std::vector<double> sorted = d2;
  std::sort(sorted.begin(), sorted.end());
  Set out;
  for (std::size_t i = 0; i < d2.size(); ++i)
    if (d2[i] <= sorted[core - 1]) {
      out.dx.push_back(s.dx[i]);
      out.dy.push_back(s.dy[i]);
      out.dz.push_back(s.dz[i]);
      out.alpha.push_back(s.alpha[i]);
      if (!s.at.empty()) out.at.push_back(s.at[i]);
    }
  return out;
}

TEST_CASE("per-point scale: a grown set that fails falls back to its core nearest points, ties included") {
  const double h = 0.5;
  const auto weighed = [&](Set s) {
    for (std::size_t i = 0; i < s.alpha.size(); ++i) {
      const double d = std::sqrt(s.dx[i] * s.dx[i] + s.dy[i] * s.dy[i] + s.dz[i] * s.dz[i]) / h;
      s.alpha[i] = 1.0 / (1.0 + d * d * d * d);
    }
    return s;
  };
  // A crease on a grid, q on its axis: distances come in equal fours. A noisy crease. A shell of
  // points at nearly one distance around q, where the k-th distance is far from a surface's guess.
  const Vec3 q(0.0, 0.0, 0.05);
  Set grid, shell;
  for (int i = -12; i <= 12; ++i)
    for (int j = -12; j <= 12; ++j) grid.add(Vec3(0.1 * i, 0.1 * j, 0.05 * std::abs(i)), q, 1.0);
  Random rng(11);
  for (int i = 0; i < 500; ++i) {
    const Vec3 u = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    shell.add(q + (i % 50 == 0 ? 0.3 : 1.0 + 1e-3 * rng.uniform(0, 1)) * u, q, 1.0);
  }
  const auto crease = [](double x, double) { return 0.5 * std::abs(x); };
  const Set noisy = noisy_patch(crease, q, h, 0.01, 5);
  for (const Set& set : {weighed(grid), weighed(shell), noisy})
    for (const std::size_t core : {std::size_t{40}, std::size_t{150}, std::size_t{301}}) {
      CAPTURE(set.alpha.size());
      CAPTURE(core);
      FitScales scales{3, h, 1e-12};  // a reference no fit of these sets meets: the grown set fails
      scales.reweigh = true;
      scales.core = core;
      const Set nearest = nearest_of(set, core);
      CHECK(nearest.alpha.size() >= core);
      const SurfaceProjection fallback = per_point(set, q, scales);
      scales.core = 0;
      const SurfaceProjection on_core = per_point(nearest, q, scales);
      CHECK(fallback.surface == on_core.surface);
      CHECK(fallback.point == on_core.point);
      CHECK(fallback.normal == on_core.normal);
      CHECK(fallback.t == on_core.t);
      CHECK(fallback.point.allFinite());
      if (&set == &noisy)
        CHECK(!(fallback.point == per_point(set, q, scales).point));  // the core's, not the set's
    }
}

TEST_CASE("per-point scale: the whole grown set first only where the core's normals agree with q's") {
  // A noisy plane whose points' normals are the plane's (flat), or turned by 40 degrees where
  // x > 0.2 (a crease near q, as the normals see it).
  const double h = 0.5;
  const Vec3 q(0.0, 0.0, 0.01);
  Set set = noisy_patch([](double, double) { return 0.0; }, q, h, 0.01, 7);
  const std::size_t n = set.alpha.size();
  for (std::size_t i = 0; i < n; ++i) set.at.push_back(static_cast<std::uint32_t>(i));
  const auto normals_of = [&](double turn_degrees) {
    std::vector<float> x(n), y(n), z(n);
    const double a = turn_degrees * std::acos(-1.0) / 180.0;
    for (std::size_t i = 0; i < n; ++i) {
      const bool turned = set.dx[i] + q.x() > 0.2;
      x[i] = static_cast<float>(turned ? std::sin(a) : 0.0);
      z[i] = static_cast<float>(turned ? std::cos(a) : 1.0);
    }
    return std::array<std::vector<float>, 3>{x, y, z};
  };
  for (const double reference : {1e-12, 1.0})  // every fit fails, or passes, the residual tests
    for (const double turn : {0.0, 40.0}) {
      CAPTURE(reference);
      CAPTURE(turn);
      const auto columns = normals_of(turn);
      FitScales scales{3, h, reference};
      scales.reweigh = true;
      scales.core = 200;
      scales.normals = {columns[0], columns[1], columns[2], 0.1};
      scales.bandwidth_degrees = 15.0;
      const SurfaceProjection whole_first = per_point(set, q, scales);
      scales.whole_where_flat = true;
      const SurfaceProjection where_flat = per_point(set, q, scales);
      // The core's choice, as the core alone would make it.
      scales.whole_where_flat = false;
      scales.core = 0;
      const SurfaceProjection fallback = per_point(nearest_of(set, 200), q, scales);
      // Flat, or a fit that fails anyway: as without the test. Turning: the core's choice, where
      // the whole set's fit would have passed.
      const SurfaceProjection& expected = turn == 0.0 || reference < 1.0 ? whole_first : fallback;
      CHECK(where_flat.surface == FittedSurface::quadric);
      CHECK(where_flat.point == expected.point);
      CHECK(where_flat.normal == expected.normal);
      CHECK(where_flat.t == expected.t);
      if (turn > 0.0 && reference == 1.0) CHECK(!(where_flat.point == whole_first.point));
    }
}

TEST_CASE("quadric thinning denoises a curved scan better than the mean on the same sets") {
  const Cloud c = noisy_sphere(20000, 1.0, 0.01, 21);
  Params p;
  p.min_support = 128;
  SpatialIndex index = build_index(c.view(), RunOptions{});
  double err[2] = {0, 0};
  for (const Fit f : {Fit::mean, Fit::quadric}) {
    p.fit = f;
    const auto prm = resolve(p, c.view(), index, RunOptions{});
    const auto r = project_queries(c.view(), c.view(), prm, std::nullopt, RunOptions{}, &index);
    for (std::size_t i = 0; i < c.size(); ++i) err[static_cast<int>(f)] += std::abs(r[i].point.norm() - 1.0);
  }
  MESSAGE("mean distance to the sphere: mean fit " << err[0] / c.size() << ", quadric " << err[1] / c.size());
  CHECK(err[1] < 0.7 * err[0]);
}

TEST_CASE("noise-adaptive defaults: the support grows with the noise, the choice follows the units") {
  CHECK(support_for_noise(0.0) == 32);
  // 36 (1 + x)^3, and below 1 spacing + 200 x (1 - x)^2 (docs/fit.md), rounded to 16.
  CHECK(support_for_noise(0.25) == 96);
  CHECK(support_for_noise(0.5) == 144);
  CHECK(support_for_noise(1.0) == 288);
  CHECK(support_for_noise(2.0) == 512);
  CHECK(support_for_noise(1e9) == 512);
  CHECK(support_for_noise(std::nan("")) == 32);
  for (double x = 0; x < 8; x += 0.25) CHECK(support_for_noise(x + 0.25) >= support_for_noise(x));
  // Past the largest support the fit's h widens: not at all below 2.1 spacings, then steadily, at
  // most twice.
  CHECK(scale_widening_for_noise(0.0) == 1.0);
  CHECK(scale_widening_for_noise(2.1) == 1.0);
  CHECK(scale_widening_for_noise(std::nan("")) == 1.0);
  CHECK(scale_widening_for_noise(3.0) == doctest::Approx(1.612));
  CHECK(scale_widening_for_noise(1e9) == 2.0);
  for (double x = 0; x < 8; x += 0.25)
    CHECK(scale_widening_for_noise(x + 0.25) >= scale_widening_for_noise(x));
  // The low-noise set: 1.5 x at 0.25 spacings, 1 at none, from 0.5 on and for a failed estimate.
  CHECK(set_growth_for_noise(0.0) == 1.0);
  CHECK(set_growth_for_noise(0.25) == doctest::Approx(1.5));
  CHECK(set_growth_for_noise(0.125) == doctest::Approx(1.25));
  CHECK(set_growth_for_noise(0.5) == 1.0);
  CHECK(set_growth_for_noise(3.0) == 1.0);
  CHECK(set_growth_for_noise(std::nan("")) == 1.0);
  // The normal weights: radius and bandwidth grow with the noise, and the fit's h with them from
  // 0.25 spacings; none past 1.25 spacings.
  CHECK(normal_weights_for_noise(0.25).radius_spacings == doctest::Approx(3.75));
  CHECK(normal_weights_for_noise(0.25).bandwidth_degrees == 10.0);
  CHECK(normal_weights_for_noise(0.25).fit_widening == 1.0);
  CHECK(normal_weights_for_noise(0.375).bandwidth_degrees == doctest::Approx(11.25));
  CHECK(normal_weights_for_noise(0.375).fit_widening == doctest::Approx(1.125));
  CHECK(normal_weights_for_noise(0.5).bandwidth_degrees == doctest::Approx(15.0));
  CHECK(normal_weights_for_noise(0.5).fit_widening == doctest::Approx(1.25));
  CHECK(normal_weights_for_noise(0.75).bandwidth_degrees == doctest::Approx(22.5));
  CHECK(normal_weights_for_noise(1.0).radius_spacings == doctest::Approx(6.0));
  CHECK(normal_weights_for_noise(1.0).bandwidth_degrees == 22.5);
  CHECK(normal_weights_for_noise(1.0).fit_widening == doctest::Approx(1.25));
  CHECK(normal_weights_for_noise(1.25).bandwidth_degrees > 0.0);
  CHECK(normal_weights_for_noise(1.3).bandwidth_degrees == 0.0);
  CHECK(normal_weights_for_noise(1.3).radius_spacings == 0.0);
  CHECK(normal_weights_for_noise(1.3).fit_widening == 1.0);
  // The flat set: 1.5 x from 0.4 to 0.6 spacings, falling to 1 at 0.3 and 0.7.
  CHECK(normal_weights_for_noise(0.25).flat_set == 1.0);
  CHECK(normal_weights_for_noise(0.3).flat_set == doctest::Approx(1.0));
  CHECK(normal_weights_for_noise(0.35).flat_set == doctest::Approx(1.25));
  CHECK(normal_weights_for_noise(0.4).flat_set == doctest::Approx(1.5));
  CHECK(normal_weights_for_noise(0.5).flat_set == 1.5);
  CHECK(normal_weights_for_noise(0.65).flat_set == doctest::Approx(1.25));
  CHECK(normal_weights_for_noise(0.7).flat_set == doctest::Approx(1.0));
  CHECK(normal_weights_for_noise(1.0).flat_set == 1.0);
  CHECK(normal_weights_for_noise(1.3).flat_set == 1.0);
  CHECK(normal_weights_for_noise(std::nan("")).bandwidth_degrees == 0.0);
  std::size_t previous = 0;
  for (const double sigma : {0.0005, 0.002, 0.008}) {
    const Cloud c = noisy_sphere(30000, 1.0, sigma, 3);
    const SpatialIndex index = build_index(c.view(), RunOptions{});
    const auto r = resolve(Params{}, c.view(), index, RunOptions{});
    MESSAGE("sigma " << sigma << ": noise estimate " << r.noise << ", min-support " << r.min_support << ", h "
                     << r.h);
    CHECK(r.min_support >= previous);
    CHECK(r.noise > 0.4 * sigma);
    CHECK(r.noise < 2.5 * sigma + 0.003);
    // S_K the 1.55 m nearest for the rule's m, which the LSP's h keeps; the fit weighs with the
    // rule's h, 2.5 x the LSP's (not widened below 2.1 spacings), and with the normal weights up to
    // 1.25 x wider from 0.25 spacings of noise (about 0.39 at sigma = 0.008; below 0.1 the others).
    const double widening = r.tuning.fit_h / (2.5 * r.h);
    CHECK(widening >= 1.0 - 1e-12);
    CHECK(widening <= 1.25 + 1e-12);
    if (sigma < 0.005) CHECK(widening == doctest::Approx(1.0));
    if (sigma > 0.005) CHECK(widening > 1.05);
    CHECK(r.min_support % 16 == 0);
    // Below the largest support S_K is grown: 1.5 x the set, its core 0.8 x it (each rounded to 16,
    // 80 and 32 for the smallest set of 49.6).
    CHECK(r.tuning.fit_core % 16 == 0);
    CHECK(r.tuning.fit_core >= 32);
    const double grown_over_core =
        static_cast<double>(r.min_support) / static_cast<double>(r.tuning.fit_core);
    CHECK(grown_over_core >= 1.5);
    CHECK(grown_over_core <= 2.5);
    // About 0.5 spacings (here at 0.39) S_K and its core are larger, S_K fitted whole only where
    // flat.
    CHECK(r.tuning.fit_whole_where_flat == (sigma > 0.005));
    previous = r.min_support;
    // The same scan in other units resolves to the same support and h in those units.
    Cloud scaled = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
      scaled.x[i] *= 1000.0;
      scaled.y[i] *= 1000.0;
      scaled.z[i] *= 1000.0;
    }
    const auto s = resolve(Params{}, scaled.view(), build_index(scaled.view(), RunOptions{}), RunOptions{});
    CHECK(s.min_support == r.min_support);
    CHECK(s.tuning.fit_core == r.tuning.fit_core);
    CHECK(s.tuning.fit_whole_where_flat == r.tuning.fit_whole_where_flat);
    CHECK(std::abs(s.h / r.h / 1000.0 - 1.0) < 1e-9);
  }
  CHECK(previous > 32);
  // At 4 spacings of noise the largest support, and the fit's h widened (the LSP's eps stays its
  // own).
  {
    const Cloud c = noisy_sphere(30000, 1.0, 0.08, 3);
    const auto r = resolve(Params{}, c.view(), build_index(c.view(), RunOptions{}), RunOptions{});
    MESSAGE("sigma 0.08: noise estimate " << r.noise << ", h " << r.h << ", fit h " << r.tuning.fit_h);
    CHECK(r.tuning.fit_h > 1.2 * 2.5 * r.h);
    // S_K grows with the fit's widening: 1.1 x 512 x widening, rounded to 16.
    const double widening = r.tuning.fit_h / (2.5 * r.h);
    CHECK(r.min_support == static_cast<std::size_t>(16.0 * std::round(1.1 * 512.0 * widening / 16.0)));
    CHECK(r.min_support > 672);
    CHECK(r.tuning.fit_core == 0);  // the grown set is below the largest support only
    CHECK(!r.tuning.fit_whole_where_flat);
    CHECK(r.eps == doctest::Approx(Params{}.eps_factor * r.h));
  }
  // Explicit choices win.
  const Cloud c = noisy_sphere(30000, 1.0, 0.008, 3);
  Params given;
  given.min_support = 20;
  given.scale = 0.05;
  const auto r = resolve(given, c.view(), build_index(c.view(), RunOptions{}), RunOptions{});
  CHECK(r.min_support == 20);
  CHECK(r.tuning.fit_core == 0);
  CHECK(!r.tuning.fit_whole_where_flat);
  CHECK(r.h == 0.05);
}

// z = a sin(2 pi f x) sin(2 pi f y) over the unit square, n points uniform in (x, y), each moved
// along the surface's normal by N(0, sigma^2): bumps of a few spacings where n is small.
Cloud noisy_bumps(std::size_t n, double a, double f, double sigma, std::uint64_t seed) {
  Random random(seed);
  std::vector<Vec3> points;
  const double w = 2 * M_PI * f;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = random.uniform(), y = random.uniform();
    const double z = a * std::sin(w * x) * std::sin(w * y);
    const Vec3 normal =
        Vec3(-a * w * std::cos(w * x) * std::sin(w * y), -a * w * std::sin(w * x) * std::cos(w * y), 1.0)
            .normalized();
    points.push_back(Vec3(x, y, z) + sigma * random.normal() * normal);
  }
  return test::make_cloud(points);
}

TEST_CASE("noise-adaptive defaults: the residual reference is the noise's, not a small cloud's misfit") {
  // 20,000 points on bumps of radius of curvature about 5 spacings, 1 spacing of noise: the rule's
  // set spans several bumps, and its residuals hold their misfit (docs/fit.md, "Reference"): 1.80
  // sigma^2 on the rule's set alone, 1.25 once halved.
  const double spacing = 1.0 / std::sqrt(20000.0), sigma = spacing;
  const Cloud bumps = noisy_bumps(20000, 0.02, 6.0, sigma, 5);
  const auto r = resolve(Params{}, bumps.view(), build_index(bumps.view(), RunOptions{}), RunOptions{});
  MESSAGE("bumps: reference " << r.tuning.fit_residual / (sigma * sigma) << " sigma^2, min-support "
                              << r.min_support);
  CHECK(r.tuning.fit_residual > 0.8 * sigma * sigma);
  CHECK(r.tuning.fit_residual < 1.5 * sigma * sigma);
  // A smooth dense scan: the first set's residuals are the noise's, and no halving is kept.
  const Cloud sphere = noisy_sphere(30000, 1.0, 0.01, 3);
  const auto s = resolve(Params{}, sphere.view(), build_index(sphere.view(), RunOptions{}), RunOptions{});
  MESSAGE("sphere: reference " << s.tuning.fit_residual / 1e-4 << " sigma^2");
  CHECK(s.tuning.fit_residual > 0.85e-4);
  CHECK(s.tuning.fit_residual < 1.2e-4);
}

TEST_CASE("noise-adaptive defaults: the same parameters for any thread count") {
  // The sample's queries run in parallel: what they choose must not depend on the schedule. (Its
  // blocks have a fixed size, whatever RunOptions::block_size says.)
  // Normal weights on at about 0.1 and 1 spacing of noise, off at about 2.4 (spacing 0.0205).
  for (const double sigma : {0.002, 0.02, 0.05}) {
    CAPTURE(sigma);
    const Cloud c = noisy_sphere(30000, 1.0, sigma, 7);
    const SpatialIndex index = build_index(c.view(), RunOptions{});
    RunOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const EngineParams a = resolve(Params{}, c.view(), index, one),
                       b = resolve(Params{}, c.view(), index, two);
    REQUIRE(a.noise > 0.0);
    CHECK(a.noise == b.noise);
    CHECK(a.h == b.h);
    CHECK(a.tuning.fit_h == b.tuning.fit_h);
    CHECK(a.eps == b.eps);
    CHECK(a.min_support == b.min_support);
    CHECK(a.tuning.fit_core == b.tuning.fit_core);
    CHECK(a.fit_scales == b.fit_scales);
    CHECK(a.tuning.fit_residual == b.tuning.fit_residual);
    CHECK(a.tuning.normal_radius == b.tuning.normal_radius);
    CHECK(a.tuning.normal_bandwidth == b.tuning.normal_bandwidth);
    CHECK((a.tuning.normal_bandwidth > 0.0) == (sigma < 0.03));
  }
}

TEST_CASE("point normals: a tilted plane's points get its normal, a lone point and a line none") {
  const Vec3 n = Vec3(0.3, -0.4, 1.0).normalized();
  const Vec3 u = n.unitOrthogonal(), v = n.cross(u);
  Cloud c;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      const Vec3 p = Vec3(5, -2, 7) + 0.01 * ((i + 0.3 * (j % 3)) * u + (j + 0.2 * (i % 5)) * v);
      c.push_point(p.x(), p.y(), p.z());
    }
  c.push_point(50, 50, 50);                                             // alone
  for (int k = 0; k < 10; ++k) c.push_point(-50 + 0.01 * k, -50, -50);  // a line
  const SpatialIndex index(c.view(), 32);
  const PointNormals normals = index.point_normals(0.035);
  REQUIRE(normals.x.size() == c.size());
  normals.ensure_all();
  std::size_t plane = 0, none = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Vec3 m(normals.x[k], normals.y[k], normals.z[k]);
    const Vec3 p = index.points().point(k);
    if (p.x() > 40 || p.x() < -40) {
      none += m.squaredNorm() == 0.0;
      continue;
    }
    plane += std::abs(std::abs(m.dot(n)) - 1.0) < 1e-6;
  }
  CHECK(plane == 1600);
  CHECK(none == 11);
  // A second call with the same radius returns the kept normals.
  CHECK(index.point_normals(0.035).x.data() == normals.x.data());
}

TEST_CASE("point normals: computed a leaf at a time on demand, from many threads, the one pass's bits") {
  const Cloud c = noisy_sphere(20000, 1.0, 0.002, 5);
  const SpatialIndex index(c.view(), 64);
  const double radius = 0.06;
  const PointNormals all = index.point_normals(radius);  // in memory: every leaf at once
  const std::size_t n = index.size();
  std::vector<float> x(n, -7.0f), y(n, -7.0f), z(n, -7.0f);
  const LeafNormals lazy(index, radius, x, y, z);
  // Runs of ascending positions, as sets are, asked for from the threads at once: some twice.
  std::vector<std::vector<std::uint32_t>> sets;
  for (std::uint32_t start = 0; start + 300 < n; start += 977) {
    std::vector<std::uint32_t> at;
    for (std::uint32_t k = start; k < start + 300; k += 1 + k % 3) at.push_back(k);
    sets.push_back(at);
    sets.push_back(at);
  }
  tbb::parallel_for(std::size_t{0}, sets.size(), [&](std::size_t i) { lazy.ensure(sets[i]); });
  std::size_t asked = 0, same = 0, untouched = 0;
  std::vector<bool> wanted(n);
  for (const auto& at : sets)
    for (const std::uint32_t k : at) wanted[k] = true;
  for (std::size_t k = 0; k < n; ++k) {
    const bool equal = x[k] == all.x[k] && y[k] == all.y[k] && z[k] == all.z[k];
    if (wanted[k]) {
      ++asked;
      same += equal;
    }
    untouched += x[k] == -7.0f;
  }
  CHECK(same == asked);
  CHECK(untouched > n / 2);  // the leaves no set reached were not computed
  lazy.ensure_all();
  CHECK(std::equal(x.begin(), x.end(), all.x.begin()));
  CHECK(std::equal(z.begin(), z.end(), all.z.begin()));
}
