// Surface fitting (docs/surface.md): B-spline surface evaluation against finite differences, the
// least-squares fit recovering a surface it can represent, the closest point, analytic patches
// recovered from noisy clouds without fold-overs, and bad boundaries refused.
#include "core/bspline_basis.hpp"
#include "ops/surface/boundary.hpp"
#include "ops/surface/closest.hpp"
#include "ops/surface/least_squares.hpp"
#include "ops/synthetic.hpp"

#include <lsproj/operations.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>

using namespace lsproj;

namespace {

BSplineSurface wavy_surface() {
  BSplineSurface s = clamped_surface(3, 2, 6, 5);
  for (std::size_t i = 0; i < s.count_u; ++i)
    for (std::size_t j = 0; j < s.count_v; ++j)
      s.pole(i, j) =
          Vec3(static_cast<double>(i), static_cast<double>(j), std::sin(1.3 * i) * std::cos(0.7 * j));
  return s;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("surface: derivatives equal finite differences, a bilinear net is its plane") {
  const BSplineSurface s = wavy_surface();
  CHECK(s.check().empty());
  const double e = 1e-5;
  for (const double u : {0.1, 0.37, 0.5, 0.9})
    for (const double v : {0.05, 0.5, 0.77}) {
      const SurfaceJet j = surface_jet(s, u, v, 2);
      CHECK((j.s - s.at(u, v)).norm() < 1e-14);
      CHECK((j.su - (s.at(u + e, v) - s.at(u - e, v)) / (2 * e)).norm() < 1e-6);
      CHECK((j.sv - (s.at(u, v + e) - s.at(u, v - e)) / (2 * e)).norm() < 1e-6);
      const SurfaceJet ju = surface_jet(s, u + e, v, 1), jd = surface_jet(s, u - e, v, 1);
      CHECK((j.suu - (ju.su - jd.su) / (2 * e)).norm() < 1e-5);
      CHECK((j.suv - (ju.sv - jd.sv) / (2 * e)).norm() < 1e-5);
    }
  BSplineSurface plane = clamped_surface(3, 3, 5, 7);
  for (std::size_t i = 0; i < 5; ++i)
    for (std::size_t j = 0; j < 7; ++j) plane.pole(i, j) = Vec3(i / 4.0, j / 6.0, 0.5 * i / 4.0 - j / 6.0);
  // The Greville abscissae of a uniform clamped cubic are not uniform: only check flatness and corners.
  CHECK((plane.at(0, 0) - Vec3(0, 0, 0)).norm() < 1e-15);
  CHECK((plane.at(1, 1) - Vec3(1, 1, -0.5)).norm() < 1e-15);
  const Vec3 p = plane.at(0.3, 0.6);
  CHECK(std::abs(0.5 * p.x() - p.y() - p.z()) < 1e-14);
  BSplineSurface bad = s;
  bad.knots_u.pop_back();
  CHECK(bad.check().find("u knots") != std::string::npos);
}

TEST_CASE("surface: least squares recovers a surface of its own space, the closest point is its foot") {
  const BSplineSurface truth = wavy_surface();
  SurfaceSamples x;
  Random rng(5);
  for (int k = 0; k < 2000; ++k) {
    x.u.push_back(rng.uniform());
    x.v.push_back(rng.uniform());
    x.x.push_back(truth.at(x.u.back(), x.v.back()));
  }
  BSplineSurface fit = clamped_surface(3, 2, 6, 5);
  fit_controls(fit, x, 0.0, {});
  for (std::size_t i = 0; i < fit.control.size(); ++i)
    CHECK((fit.control[i] - truth.control[i]).norm() < 1e-8);
  const SurfaceJet j = surface_jet(truth, 0.4, 0.6, 1);
  const Vec3 n = j.su.cross(j.sv).normalized();
  const SurfaceFoot f = closest_point(truth, j.s + 0.05 * n, 0.3, 0.7);
  CHECK(f.inside);
  CHECK(std::abs(f.u - 0.4) < 1e-9);
  CHECK(std::abs(f.v - 0.6) < 1e-9);
  CHECK(std::abs(f.distance - 0.05) < 1e-9);
  // Beyond the u = 0 edge, off the surface's extension: outside.
  const SurfaceJet e0 = surface_jet(truth, 0, 0.5, 1);
  CHECK_FALSE(closest_point(truth, e0.s - 0.5 * e0.su.normalized(), 0.1, 0.5).inside);
}

TEST_CASE("surface: sharpest corners of a sampled rectangle, bad boundaries are refused") {
  const auto outline = patch_outline(PatchShape::folded_cylinder, 20);
  const auto k = sharpest_corners(outline);
  CHECK(k == std::array<std::size_t, 4>{0, 20, 40, 60});
  std::vector<Vec3> open = outline;
  open.resize(70);  // the last side stops short: a gap of 10 segments
  CHECK(error_of([&] { patch_boundary(open, std::vector<std::size_t>{}); }).find("open") !=
        std::string::npos);
  std::vector<Vec3> crossed = {Vec3(0, 0, 0), Vec3(1, 1, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  CHECK(error_of([&] { patch_boundary(crossed, std::vector<std::size_t>{}); }).find("intersects itself") !=
        std::string::npos);
  CHECK(error_of([&] {
          patch_boundary({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0)}, std::vector<std::size_t>{});
        }).find("at least 4") != std::string::npos);
  CHECK(error_of([&] {
          patch_boundary(outline, std::vector<std::size_t>{0, 20, 40, 80});
        }).find("out of range") != std::string::npos);
  CHECK(error_of([&] {
          patch_boundary(outline, std::vector<std::size_t>{0, 40, 20, 60});
        }).find("order") != std::string::npos);
  CHECK(error_of([&] {
          patch_boundary(outline, std::vector<std::size_t>{0, 20, 40});
        }).find("needs 4 corners") != std::string::npos);
  // A circle has no corners to choose.
  std::vector<Vec3> circle;
  for (int i = 0; i < 100; ++i) circle.emplace_back(std::cos(i * 0.0628318), std::sin(i * 0.0628318), 0);
  CHECK(error_of([&] { patch_boundary(circle, std::vector<std::size_t>{}); }).find("a patch needs 4") !=
        std::string::npos);
  // Closing the polyline with its first point again changes nothing.
  std::vector<Vec3> closed = outline;
  closed.push_back(outline.front());
  CHECK(patch_boundary(closed, std::vector<std::size_t>{}).corners == k);
}

TEST_CASE("surface: noisy patches are recovered within a third of the noise, edges kept, no fold-over") {
  // A cylinder folded over every plane, and a long twisted strip (whose edges the DBS once lost).
  for (const PatchShape shape : {PatchShape::folded_cylinder, PatchShape::helicoid}) {
    CAPTURE(static_cast<int>(shape));
    const double margin = 0.04;
    const Cloud clean = noisy_patch(shape, 60000, 0.0, margin, 7);
    const double sigma = 0.002 * clean.bounds().diagonal();
    const Cloud noisy = noisy_patch(shape, 60000, sigma, margin, 7);
    const SurfaceResult r = fit_surface(noisy, patch_outline(shape, 40));
    MESSAGE("rms ", r.report.rms / sigma, " sigma, ", r.surface.count_u, " x ", r.surface.count_v, ", used ",
            r.report.points_used, ", dbs rounds ", r.report.iterations);
    CHECK(r.report.fold_overs == 0);
    CHECK(r.surface.check().empty());
    CHECK(r.report.rms > 0.8 * sigma);
    CHECK(r.report.rms < 1.2 * sigma);
    // The points inside the boundary are used, up to those a few sigma from its edges.
    const double inside = 60000 / ((1 + 2 * margin) * (1 + 2 * margin));
    CHECK(static_cast<double>(r.report.points_used) > 0.95 * inside);
    CHECK(r.report.points_outside > 0);
    double sum = 0;
    int count = 0;
    for (int i = 0; i <= 50; ++i)
      for (int j = 0; j <= 50; ++j) {
        const double d = distance_to_patch(shape, r.surface.at(i / 50.0, j / 50.0));
        sum += d * d;
        ++count;
      }
    const double true_rms = std::sqrt(sum / count);
    MESSAGE("fitted to true rms ", true_rms / sigma, " sigma");
    CHECK(true_rms < 0.3 * sigma);
    // Its corners are the boundary's.
    for (const auto& [u, v] : {std::pair{0.0, 0.0}, {1.0, 0.0}, {0.0, 1.0}, {1.0, 1.0}})
      CHECK((r.surface.at(u, v) - patch_point(shape, u, v)).norm() < 3 * sigma);
  }
}

TEST_CASE("surface: a hole in the scan is bridged by the fairing") {
  const double sigma = 0.006;
  Cloud noisy = noisy_patch(PatchShape::saddle, 60000, sigma, 0.04, 9);
  Cloud holed;
  for (std::size_t i = 0; i < noisy.size(); ++i)
    if (std::hypot(noisy.x[i], noisy.y[i]) > 0.3) holed.push_point(noisy.x[i], noisy.y[i], noisy.z[i]);
  const SurfaceResult r = fit_surface(holed, patch_outline(PatchShape::saddle, 40));
  CHECK(r.report.fold_overs == 0);
  CHECK(r.report.converged);
  double sum = 0;
  int count = 0;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) {
      const Vec3 p = r.surface.at(i / 40.0, j / 40.0);
      if (std::hypot(p.x(), p.y()) > 0.3) continue;
      sum += std::pow(distance_to_patch(PatchShape::saddle, p), 2);
      ++count;
    }
  REQUIRE(count > 50);
  MESSAGE("in the hole: fitted to true rms ", std::sqrt(sum / count) / sigma, " sigma");
  CHECK(std::sqrt(sum / count) < 0.3 * sigma);
}

TEST_CASE("surface: a boundary far from the cloud and a region with too few points are refused") {
  const Cloud cloud = noisy_patch(PatchShape::wave, 20000, 0.002, 0.0, 3);
  auto outline = patch_outline(PatchShape::wave, 10);
  auto far = outline;
  for (auto& p : far) p.z() += 5;
  CHECK(error_of([&] { fit_surface(cloud, far); }).find("from the cloud") != std::string::npos);
  // A tiny square on the cloud holds a handful of points.
  const std::vector<Vec3> tiny = {Vec3(0.5, 0.5, 0), Vec3(0.505, 0.5, 0), Vec3(0.505, 0.505, 0),
                                  Vec3(0.5, 0.505, 0)};
  Cloud flat = noisy_patch(PatchShape::wave, 20000, 0.0, 0.0, 3);
  for (auto& z : flat.z) z = 0;
  CHECK(error_of([&] { fit_surface(flat, tiny); }).find("too few") != std::string::npos);
  SurfaceOptions o;
  o.control_u = 3;
  o.control_v = 8;
  CHECK(error_of([&] { fit_surface(cloud, outline, {}, o); }).find("control counts") != std::string::npos);
}
