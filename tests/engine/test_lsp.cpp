#include "engine/index.hpp"
#include "engine/lsp.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace lsproj;
using lsproj::test::grid_plane;
using lsproj::test::make_cloud;

namespace {

EngineParams fixed(double h, double eps = 1e-10, int iters = 100, std::size_t m = 0) {
  EngineParams r;
  r.h = h;
  r.eps = eps;
  r.max_iters = iters;
  r.min_support = m;
  r.fit = Fit::mean;  // the literal spec's p*
  return r;
}

std::vector<Vec3> points_of(const Cloud& c) {
  std::vector<Vec3> v;
  for (std::size_t i = 0; i < c.size(); ++i) v.push_back(c.point(i));
  return v;
}

}  // namespace

TEST_CASE("a query above the centre of a symmetric grid lands on the plane below it") {
  const Cloud grid = grid_plane(21);
  DirectScratch s;
  for (double height : {0.5, 2.0, 7.0}) {
    const auto r = project_lsp_direct(grid.view(), Vec3(0, 0, height), fixed(1.0), s);
    CHECK(std::abs(r.point.x()) < 1e-12);
    CHECK(std::abs(r.point.y()) < 1e-12);
    CHECK(std::abs(r.point.z()) < 1e-12);
    CHECK(r.direction.z() == doctest::Approx(-1.0));
    CHECK(r.t == doctest::Approx(height));
  }
}

TEST_CASE("on a sampled sphere the LSP direction is radial") {
  const Cloud sphere = fibonacci_sphere(20000, 1.0);
  DirectScratch s;
  Random rng(3);
  for (int k = 0; k < 20; ++k) {
    const Vec3 dir = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    for (double r0 : {1.3, 0.8}) {
      const auto r = project_lsp_direct(sphere.view(), r0 * dir, fixed(0.1, 1e-9, 100, 64), s);
      // Outside the sphere the projection points back to the centre, inside it points away.
      CHECK(r.direction.dot(r0 > 1 ? -dir : dir) > std::cos(1.0 * M_PI / 180.0));
      CHECK(std::abs(r.point.norm() - 1.0) < 0.01);
    }
  }
}

TEST_CASE("p* is the weighted mean of the working set (spec §3)") {
  Random rng(11);
  Cloud c;
  for (int i = 0; i < 200; ++i) c.push_point(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.1 * rng.normal());
  const Vec3 q(0.2, -0.1, 0.5);
  DirectScratch s;
  const auto r = project_lsp_direct(c.view(), q, fixed(0.3, 0.0, 1), s);  // one pass: S = C
  double c0 = 0.0;
  Vec3 sum = Vec3::Zero();
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double d = (c.point(i) - q).norm() / 0.3;
    const double a = 1.0 / (1.0 + d * d * d * d);
    c0 += a;
    sum += a * c.point(i);
  }
  CHECK((r.point - sum / c0).norm() < 1e-14);
  CHECK(r.t == doctest::Approx((sum / c0 - q).norm()).epsilon(1e-12));
  CHECK((r.direction - (sum / c0 - q).normalized()).norm() < 1e-12);
  CHECK(r.stop == StopReason::max_iters);
  CHECK(r.iterations == 1);
  CHECK(r.support == 200);
}

TEST_CASE("DP's t equals an independent 1-D least-squares minimum") {
  Random rng(5);
  Cloud c;
  for (int i = 0; i < 300; ++i)
    c.push_point(rng.uniform(-2, 2), rng.uniform(-2, 2), 0.3 * std::sin(rng.uniform(0, 6)));
  const Vec3 q(0.3, 0.4, 1.5), n = Vec3(0.2, -0.1, -1.0).normalized();
  const double h = 0.7;
  DirectScratch s;
  const auto r = project_dp_direct(c.view(), q, n, fixed(h, 0.0, 1), s);
  // E(t) = sum alpha_i |q + t n - p_i|^2 over the whole cloud, minimised by golden-section search.
  auto E = [&](double t) {
    double e = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double d = (c.point(i) - q).norm() / h;
      e += (q + t * n - c.point(i)).squaredNorm() / (1.0 + d * d * d * d);
    }
    return e;
  };
  double lo = -5, hi = 5;
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 200; ++it) {
    const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
    (E(a) < E(b) ? hi : lo) = (E(a) < E(b) ? b : a);
  }
  CHECK(r.t == doctest::Approx((lo + hi) / 2).epsilon(1e-7));
  CHECK((r.point - (q + r.t * n)).norm() < 1e-14);
  CHECK((r.direction - n).norm() < 1e-15);
  // A non-unit direction gives the same point: it is normalised.
  const auto r2 = project_dp_direct(c.view(), q, 3.0 * n, fixed(h, 0.0, 1), s);
  CHECK((r2.point - r.point).norm() < 1e-14);
}

TEST_CASE("a hand-checked cloud walked pass by pass through spec §4") {
  // Points on the x axis at 0..4, query at the origin, h = 1:
  // alpha = 1, 1/2, 1/17, 1/82, 1/257; c0 = 1.5749..., alpha_mean = 0.31498...
  // pass 1: alpha_lim = mean + (1 - mean) / 11 = 0.37726...  -> S2 = {0, 1}
  // pass 2: c0 = 1.5, mean 0.75, alpha_lim = 0.75 + 0.25 / 10 = 0.775 -> S3 = {0}
  // pass 3: p* = 0, t = 0, |t2 - t3| = 1/3 -> not converged; S4 = {0}
  // pass 4: t = 0 = t3 -> converged with support 1.
  const Cloud c = make_cloud({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {4, 0, 0}});
  std::vector<PassTrace> trace;
  DirectScratch s;
  s.trace = &trace;
  const auto r = project_lsp_direct(c.view(), Vec3::Zero(), fixed(1.0, 1e-12), s);
  const double c0 = 1.0 + 0.5 + 1.0 / 17 + 1.0 / 82 + 1.0 / 257;
  REQUIRE(trace.size() == 4);
  CHECK(trace[0].set_size == 5);
  CHECK(trace[0].alpha_limit == doctest::Approx(c0 / 5 + (1 - c0 / 5) / 11).epsilon(1e-15));
  CHECK(trace[0].kept == 2);
  CHECK(trace[1].set_size == 2);
  CHECK(trace[1].t == doctest::Approx(1.0 / 3.0).epsilon(1e-15));
  CHECK(trace[1].alpha_limit == doctest::Approx(0.775).epsilon(1e-15));
  CHECK(trace[1].kept == 1);
  CHECK(trace[2].set_size == 1);
  CHECK(trace[2].t == 0.0);
  CHECK(trace[3].set_size == 1);
  CHECK(r.iterations == 4);
  CHECK(r.support == 1);
  CHECK(r.stop == StopReason::converged);
  CHECK(r.point.norm() == 0.0);
  CHECK(r.direction.norm() == 0.0);  // m = 0: direction undefined, reported as zero

  // With min-support 2 it stops before S3 = {0}, returning the pass-2 point (1/3, 0, 0).
  trace.clear();
  const auto m2 = project_lsp_direct(c.view(), Vec3::Zero(), fixed(1.0, 1e-12, 100, 2), s);
  CHECK(m2.stop == StopReason::min_support);
  CHECK(m2.iterations == 2);
  CHECK(m2.support == 2);
  CHECK(m2.point.x() == doctest::Approx(1.0 / 3.0).epsilon(1e-15));
}

TEST_CASE("the first alpha_lim divisor is 11, and from K = 11 on it is 2") {
  CHECK(alpha_limit(1, 0.0, 11.0) == doctest::Approx(1.0));
  CHECK(alpha_limit(10, 0.0, 2.0) == doctest::Approx(1.0));
  CHECK(alpha_limit(11, 0.0, 2.0) == doctest::Approx(1.0));
  CHECK(alpha_limit(50, 1.0, 3.0) == doctest::Approx(2.0));
  CHECK(alpha_limit(11, 0.5, 0.5) == 0.5);  // never above alpha_max
}

TEST_CASE("ties at alpha_lim are kept") {
  // Three points at distance exactly 1 from the query: equal weights 1/2, so alpha_lim = alpha_i.
  // Dropping ties would empty the set; keeping them converges at K = 2 with all three.
  const Cloud c = make_cloud({{1, 0, 0}, {0, 1, 0}, {0, 0, 1}});
  DirectScratch s;
  const auto r = project_lsp_direct(c.view(), Vec3::Zero(), fixed(1.0, 1e-12), s);
  CHECK(r.iterations == 2);
  CHECK(r.support == 3);
  CHECK(r.stop == StopReason::converged);
  CHECK((r.point - Vec3(1, 1, 1) / 3.0).norm() < 1e-15);
}

TEST_CASE("stop reasons: converged, max-iters, min-support") {
  Random rng(2);
  Cloud c;
  for (int i = 0; i < 500; ++i) c.push_point(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.05 * rng.normal());
  DirectScratch s;
  const Vec3 q(0.1, 0.1, 0.4);
  const auto conv = project_lsp_direct(c.view(), q, fixed(0.2, 1e-6), s);
  CHECK(conv.stop == StopReason::converged);
  const auto capped = project_lsp_direct(c.view(), q, fixed(0.2, 1e-6, 2), s);
  CHECK(capped.stop == StopReason::max_iters);
  CHECK(capped.iterations == 2);
  const auto supported = project_lsp_direct(c.view(), q, fixed(0.2, 1e-6, 100, 50), s);
  CHECK(supported.stop == StopReason::min_support);
  CHECK(supported.support >= 50);
}

TEST_CASE("the direct evaluation matches the literal spec §4 on random clouds and presets") {
  Random rng(99);
  for (int trial = 0; trial < 30; ++trial) {
    Cloud c;
    const int n = 20 + trial * 7;
    for (int i = 0; i < n; ++i) c.push_point(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.2 * rng.normal());
    // duplicates and a query equal to a cloud point
    c.push_point(c.x[0], c.y[0], c.z[0]);
    const auto pts = points_of(c);
    const Vec3 queries[] = {c.point(3), Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.5), Vec3(3, 3, 3)};
    const EngineParams presets[] = {fixed(1.0, 1e-4), fixed(0.2, 1e-6, 100, 5), fixed(0.1, 1e-8, 7, 0)};
    DirectScratch s;
    for (const auto& q : queries)
      for (const auto& prm : presets) {
        const auto lit = test::literal_point_lsp(pts, q, prm);
        const auto r = project_lsp_direct(c.view(), q, prm, s);
        CHECK(r.iterations == lit.K);
        CHECK(r.support == lit.support);
        CHECK(r.stop == lit.stop);
        CHECK((r.point - lit.point).norm() < 1e-12);
      }
  }
}

TEST_CASE("the default parameters are independent of the cloud's units") {
  const Cloud base = noisy_sphere(1500, 1.0, 0.02, 4);
  const Params defaults;
  const auto r1 = resolve(defaults, estimate_spacing(base.view()));
  for (double unit : {1000.0, 0.0254, 1.0 / 1024.0}) {
    Cloud scaled = base;
    for (auto* col : {&scaled.x, &scaled.y, &scaled.z})
      for (auto& v : *col) v *= unit;
    const auto r2 = resolve(defaults, estimate_spacing(scaled.view()));
    CHECK(r2.h == doctest::Approx(r1.h * unit).epsilon(1e-12));
    RunOptions run;
    const auto a = project_queries(base.view(), base.view(), r1, std::nullopt, run);
    const auto b = project_queries(scaled.view(), scaled.view(), r2, std::nullopt, run);
    for (std::size_t i = 0; i < a.size(); ++i) {
      REQUIRE(a[i].iterations == b[i].iterations);
      REQUIRE(a[i].support == b[i].support);
      REQUIRE(a[i].stop == b[i].stop);
      REQUIRE((a[i].point * unit - b[i].point).norm() < 1e-12 * unit);
    }
  }
  // The paper preset is not: h = 1 whatever the units.
  CHECK(resolve(Params::paper(), 123.0).h == 1.0);
}

TEST_CASE("georeferenced offsets keep their precision") {
  const Cloud base = noisy_sphere(1000, 1.0, 0.01, 8);
  const Vec3 offset(5e5, 5e6, 120.0);
  Cloud shifted = base;
  for (std::size_t i = 0; i < base.size(); ++i) {
    shifted.x[i] += offset.x();
    shifted.y[i] += offset.y();
    shifted.z[i] += offset.z();
  }
  const auto prm = fixed(0.05, 1e-7, 100, 16);
  DirectScratch s;
  for (std::size_t i = 0; i < base.size(); i += 37) {
    const auto a = project_lsp_direct(base.view(), base.point(i), prm, s);
    const auto b = project_lsp_direct(shifted.view(), shifted.point(i), prm, s);
    CHECK(a.support == b.support);
    CHECK((b.point - offset - a.point).norm() < 1e-8);
  }
}

TEST_CASE("thinning reads the original cloud and moves points towards the surface") {
  Cloud c = noisy_sphere(8000, 1.0, 0.01, 12);
  const Cloud original = c;
  const auto prm = resolve(Params{}, estimate_spacing(c.view()));
  RunOptions exact;
  exact.exact = true;
  const RunStats stats = thin_in_place(c, prm, exact);
  CHECK(stats.count() == c.size());
  double before = 0, after = 0;
  DirectScratch s;
  // The direct evaluation runs on the index's points (their order is the sets' order).
  const SpatialIndex index(original.view());
  for (std::size_t i = 0; i < c.size(); ++i) {
    before += distance_to_sphere(original.point(i), 1.0);
    after += distance_to_sphere(c.point(i), 1.0);
    if (i % 101 == 0) {  // each projection is of the unmodified cloud
      const auto r = project_lsp_direct(index.points(), original.point(i), prm, s);
      CHECK((r.point - c.point(i)).norm() == 0.0);
    }
  }
  MESSAGE("thinning: mean distance after / before = " << after / before);
  CHECK(after < 0.5 * before);
}

TEST_CASE("results are identical for any thread count and block size") {
  const Cloud c = noisy_sphere(2000, 1.0, 0.02, 21);
  const auto prm = resolve(Params{}, estimate_spacing(c.view()));
  RunOptions one;
  one.threads = 1;
  one.block_size = 1000;
  RunOptions two;
  two.threads = 2;
  two.block_size = 7;
  const auto a = project_queries(c.view(), c.view(), prm, std::nullopt, one);
  const auto b = project_queries(c.view(), c.view(), prm, std::nullopt, two);
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a[i].point == b[i].point);
    REQUIRE(a[i].t == b[i].t);
    REQUIRE(a[i].support == b[i].support);
  }
}

TEST_CASE("spacing: median nearest distinct neighbour, blind to duplicates") {
  Cloud g = grid_plane(30);
  CHECK(estimate_spacing(g.view()) == doctest::Approx(1.0));
  const Cloud copy = g;
  g.append(copy);  // every point doubled
  CHECK(estimate_spacing(g.view()) == doctest::Approx(1.0));
  CHECK(estimate_spacing(make_cloud({{1, 1, 1}}).view()) == 0.0);
  CHECK(estimate_spacing(make_cloud({{1, 1, 1}, {1, 1, 1}}).view()) == 0.0);
  CHECK(resolve(Params{}, 0.0).h == 1.0);  // degenerate cloud: documented fallback
}

TEST_CASE("bad parameters and empty clouds are refused") {
  Params p;
  p.scale = -1.0;
  CHECK_THROWS_AS(resolve(p, 1.0), std::invalid_argument);
  p = Params{};
  p.max_iters = 0;
  CHECK_THROWS_AS(resolve(p, 1.0), std::invalid_argument);
  DirectScratch s;
  const Cloud empty;
  CHECK_THROWS_AS(project_lsp_direct(empty.view(), Vec3::Zero(), fixed(1.0), s), std::invalid_argument);
  const Cloud one = make_cloud({{0, 0, 0}});
  CHECK_THROWS_AS(project_dp_direct(one.view(), Vec3::Zero(), Vec3::Zero(), fixed(1.0), s),
                  std::invalid_argument);
}

TEST_CASE("queries far outside the cloud still project to the cloud's weighted mean") {
  const Cloud c = make_cloud({{0, 0, 0}, {1, 0, 0}});
  DirectScratch s;
  const auto r = project_lsp_direct(c.view(), Vec3(1e100, 0, 0), fixed(1.0, 0.0, 1), s);
  CHECK(std::isfinite(r.point.x()));
  CHECK(r.point.x() >= 0.0);
  CHECK(r.point.x() <= 1.0);
}
