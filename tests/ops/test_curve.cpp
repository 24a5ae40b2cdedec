// Curves (spec §5.3) and contours (spec §5.4): B-spline evaluation and interpolation, polyline
// sampling and smoothing, curves projected onto a noisy cylinder, a contour found on a ring.
#include "engine/spacing.hpp"
#include "ops/contour.hpp"
#include "ops/curve.hpp"
#include "ops/synthetic.hpp"

#include <doctest/doctest.h>
#include <unsupported/Eigen/Splines>

#include <cmath>

using namespace lsproj;

TEST_CASE("curve: de Boor evaluation equals Eigen's spline, check() names what is wrong") {
  BSplineCurve c;
  c.degree = 3;
  c.knots = {0, 0, 0, 0, 0.3, 0.7, 1, 1, 1, 1};
  c.control = {Vec3(0, 0, 0), Vec3(1, 2, 0), Vec3(2, -1, 1), Vec3(3, 0, 2), Vec3(4, 1, 0), Vec3(5, 0, 0)};
  CHECK(c.check().empty());
  Eigen::Spline<double, 3>::KnotVectorType k(10);
  for (int i = 0; i < 10; ++i) k(i) = c.knots[static_cast<std::size_t>(i)];
  Eigen::Matrix3Xd ctrl(3, 6);
  for (int i = 0; i < 6; ++i) ctrl.col(i) = c.control[static_cast<std::size_t>(i)];
  const Eigen::Spline<double, 3> e(k, ctrl);
  for (double u : {0.0, 0.1, 0.3, 0.5, 0.99, 1.0}) CHECK((c.at(u) - e(u).matrix()).norm() < 1e-12);
  BSplineCurve bad = c;
  bad.knots.pop_back();
  CHECK(bad.check().find("knots") != std::string::npos);
  bad = c;
  std::swap(bad.knots[4], bad.knots[5]);
  CHECK(bad.check().find("decrease") != std::string::npos);
  bad = c;
  bad.degree = 0;
  CHECK(!bad.check().empty());
}

TEST_CASE("curve: interpolation passes through its points, open and closed") {
  std::vector<Vec3> pts;
  for (int i = 0; i < 12; ++i) pts.emplace_back(std::cos(i * 0.5), std::sin(i * 0.5), 0.1 * i);
  const BSplineCurve open = interpolate_bspline(pts);
  CHECK((open.at(open.first()) - pts.front()).norm() < 1e-9);
  CHECK((open.at(open.last()) - pts.back()).norm() < 1e-9);
  CHECK(max_distance_to_polyline(pts, sample_curve(open, 2000), false) < 1e-3);
  const BSplineCurve closed = interpolate_bspline(pts, true);
  CHECK(closed.closed);
  CHECK(closed.check().empty());
  for (std::size_t i = 0; i < pts.size(); ++i)
    CHECK((closed.at(static_cast<double>(i)) - pts[i]).norm() < 1e-9);
  CHECK((closed.at(closed.last()) - closed.at(closed.first())).norm() < 1e-9);
  const std::vector<Vec3> same(5, Vec3(1, 2, 3));
  for (bool c : {false, true}) {
    const BSplineCurve point = interpolate_bspline(same, c);
    CHECK(point.check().empty());
    CHECK(point.at(0.5) == Vec3(1, 2, 3));
  }
}

TEST_CASE("curve: arc-length sampling is even, smoothing keeps lines and damps zig-zags") {
  const std::vector<Vec3> l = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 3, 0)};
  const auto s = sample_polyline(l, 5);
  REQUIRE(s.size() == 5);
  for (std::size_t i = 1; i < s.size(); ++i)
    CHECK((s[i] - s[i - 1]).norm() == doctest::Approx(1.0).epsilon(1e-12));
  std::vector<Vec3> line, zig;
  for (int i = 0; i < 30; ++i) {
    line.emplace_back(i, 2.0 * i, -i);
    zig.emplace_back(i, i % 2 ? 0.5 : -0.5, 0);
  }
  const auto kept = smooth_polyline(line, 10.0);
  for (std::size_t i = 0; i < line.size(); ++i) CHECK((kept[i] - line[i]).norm() < 1e-9);
  const auto calm = smooth_polyline(zig, 1.0);
  double before = 0, after = 0;
  for (std::size_t i = 1; i + 1 < zig.size(); ++i) {
    before += (zig[i - 1] - 2 * zig[i] + zig[i + 1]).norm();
    after += (calm[i - 1] - 2 * calm[i] + calm[i + 1]).norm();
  }
  CHECK(after < 0.2 * before);
  CHECK(smooth_polyline(zig, 0.0) == zig);
}

TEST_CASE("curve: a helix 0.3 off a noisy cylinder lands on it") {
  Random rng(3);
  Cloud cyl;
  for (int i = 0; i < 12516; ++i) {
    const double t = rng.uniform(0, 2 * M_PI), r = 1.0 + 0.01 * rng.normal();
    cyl.push_point(r * std::cos(t), r * std::sin(t), rng.uniform(0, 4));
  }
  std::vector<Vec3> helix;
  for (int k = 0; k < 100; ++k)
    helix.emplace_back(1.3 * std::cos(0.05 * k), 1.3 * std::sin(0.05 * k), 0.5 + 0.02 * k);
  const auto prm = resolve(Params{}, estimate_spacing(cyl.view()));
  const auto projected = project_points(cyl.view(), sample_polyline(helix, 200), prm, RunOptions{});
  const auto fitted = interpolate_bspline(smooth_polyline(projected, 1.0));
  double worst = 0;
  for (const auto& p : sample_curve(fitted, 1000))
    worst = std::max(worst, std::abs(std::hypot(p.x(), p.y()) - 1.0));
  MESSAGE("largest distance of the fitted curve to the cylinder: " << worst);
  CHECK(worst < 0.02);
}

TEST_CASE("contour: a circle started outside a noisy ring of pixels converges onto the ring") {
  Random rng(4);
  Cloud pixels;
  for (int y = 0; y < 160; ++y)
    for (int x = 0; x < 200; ++x) {
      const double r = std::hypot(x - 100.0, y - 80.0);
      if (std::abs(r - 50.0) < 4.0 || rng.uniform() < 0.02) pixels.push_point(x, y, 0);  // ring plus speckle
    }
  // The start lies 25 px from the ring through speckle: each sample's min-support set is its m
  // nearest pixels (spec §4), so the support must reach the ring (16 nearest and h = 4 spacings
  // stop on speckle, 48 px off; with m = 128 and h = 8 spacings the curve reaches the ring).
  Params p;
  p.min_support = 128;
  p.scale_factor = 8.0;
  const auto prm = resolve(p, estimate_spacing(pixels.view()));
  ContourOptions o;
  o.tolerance = 0.05;  // px: speckle keeps the samples sliding by a few hundredths
  const ContourResult r =
      fit_contour(pixels.view(), circle_points(Vec3(95, 85, 0), 75, 64), prm, o, RunOptions{});
  MESSAGE("last changes " << r.changes[r.changes.size() - 2] << " " << r.changes.back());
  CHECK(r.converged);
  double worst = 0;
  for (const auto& p : sample_curve(r.curve, 500))
    worst = std::max(worst, std::abs(std::hypot(p.x() - 100, p.y() - 80) - 50.0));
  MESSAGE(r.rounds << " rounds, farthest from the ring's centre line: " << worst << " px");
  CHECK(worst < 4.0);
  CHECK(r.curve.closed);
}
