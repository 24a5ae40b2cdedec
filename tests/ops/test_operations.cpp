// The public one-call operations against the internal stages they wrap: the same parameters, the
// same results, the index built inside or shared.
#include <lsproj/lsproj.hpp>

#include "engine/auto_params.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "ops/normals.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace lsproj;

namespace {

bool same_points(const std::vector<Projection>& a, const std::vector<Projection>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].point != b[i].point || a[i].support != b[i].support || a[i].stop != b[i].stop) return false;
  return true;
}

}  // namespace

TEST_CASE("EngineParams{} holds the library's defaults that need no cloud") {
  const EngineParams d{}, r = resolve(Params{}, 0.0);
  CHECK(d.h == r.h);
  CHECK(d.eps == r.eps);
  CHECK(d.max_iters == r.max_iters);
  CHECK(d.min_support == r.min_support);
  CHECK(d.fit == r.fit);
}

TEST_CASE("thin and project resolve the defaults from the cloud as the stages do") {
  const Cloud scan = noisy_sphere(6000, 1.0, 0.01, 3);
  RunOptions run;
  run.threads = 2;
  const SpatialIndex index = build_index(scan.view(), run);
  const EngineParams expected = resolve(Params{}, scan.view(), index, run);

  Cloud staged = scan;
  const RunStats staged_stats = thin_in_place(staged, expected, run, &index);
  Cloud called = scan;
  const Report report = thin(called);
  CHECK(report.params.h == expected.h);
  CHECK(report.params.min_support == expected.min_support);
  CHECK(report.params.noise == expected.noise);
  CHECK(called.x == staged.x);
  CHECK(called.y == staged.y);
  CHECK(called.z == staged.z);
  CHECK(report.stats.stops == staged_stats.stops);
  CHECK(report.stats.count() == scan.size());

  const Cloud queries = noisy_sphere(300, 1.05, 0.0, 9);
  const auto direct = project_queries(scan.view(), queries.view(), expected, std::nullopt, run, &index);
  const Index shared(scan, run);
  Report pr;
  CHECK(same_points(project(scan, queries, {}, run, &shared, &pr), direct));
  CHECK(same_points(project(scan, queries), direct));
  CHECK(pr.params.h == expected.h);
  const auto along = project_along(scan, queries, Vec3(0, 0, 2), {}, run, &shared);
  CHECK(
      same_points(along, project_queries(scan.view(), queries.view(), expected, Vec3(0, 0, 1), run, &index)));
}

TEST_CASE(
    "interleaved points read in place give the bits of their cloud: thin, project, normals, the index") {
  const Cloud scan = noisy_sphere(5000, 1.0, 0.01, 5);
  std::vector<double> xyz;  // x0 y0 z0 x1 ..., as a C-contiguous (N, 3) array holds them
  for (std::size_t i = 0; i < scan.size(); ++i) xyz.insert(xyz.end(), {scan.x[i], scan.y[i], scan.z[i]});
  const CloudView interleaved = CloudView::interleaved(xyz.data(), scan.size());
  CHECK(interleaved.x.stride() == 3);
  CHECK(interleaved.point(17) == scan.point(17));
  RunOptions run;
  run.threads = 2;

  Cloud in_place = scan;
  const Report expected = thin(in_place, {}, run);
  Cloud moved;
  const Report report = thin(interleaved, moved, {}, run);
  CHECK(report.params.min_support == expected.params.min_support);
  CHECK(report.params.h == expected.params.h);
  CHECK(moved.x == in_place.x);
  CHECK(moved.y == in_place.y);
  CHECK(moved.z == in_place.z);
  // The view may read the cloud it writes to.
  Cloud same = scan;
  thin(same.view(), same, {}, run);
  CHECK(same.x == in_place.x);

  const Cloud queries = noisy_sphere(200, 1.05, 0.0, 4);
  std::vector<double> qxyz;
  for (std::size_t i = 0; i < queries.size(); ++i)
    qxyz.insert(qxyz.end(), {queries.x[i], queries.y[i], queries.z[i]});
  const CloudView qview = CloudView::interleaved(qxyz.data(), queries.size());
  CHECK(same_points(project(interleaved, qview, {}, run), project(scan, queries, {}, run)));
  const Index index(interleaved, run);
  CHECK(same_points(project(interleaved, qview, {}, run, &index), project(scan, queries, {}, run)));
  CHECK(normals(interleaved, {}, {}, run) == normals(scan, {}, {}, run));
  const std::vector<Vec3> line{{-1.2, 0, 0.1}, {1.2, 0, 0.1}};
  CHECK(curve_onto(interleaved, line, {}, {.samples = 40}, run).projected ==
        curve_onto(scan, line, {}, {.samples = 40}, run).projected);
  const ContourOptions co{.samples = 32};
  CHECK(contour(interleaved, circle_points(Vec3::Zero(), 1.3, 32), {}, co, run).points ==
        contour(scan, circle_points(Vec3::Zero(), 1.3, 32), {}, co, run).points);
  std::vector<double> shifted = xyz;
  for (std::size_t i = 0; i < shifted.size(); i += 3) shifted[i] += 0.01;
  Cloud moved_scan = scan;
  for (double& x : moved_scan.x) x += 0.01;
  CHECK(register_clouds(CloudView::interleaved(shifted.data(), scan.size()), interleaved, {}, {}, run)
            .transform == register_clouds(moved_scan, scan, {}, {}, run).transform);

  // A strided column is not a span, and the columns of a view share one stride.
  CHECK_THROWS_AS(static_cast<void>(interleaved.x.contiguous()), std::logic_error);
  const CloudView mixed{interleaved.x, scan.y, scan.z};
  CHECK_THROWS_AS(Index(mixed, run), std::invalid_argument);
}

TEST_CASE("normals, curve, contour and register run through one call each") {
  const Cloud scan = noisy_sphere(4000, 1.0, 0.005, 5);
  NormalStats stats;
  const auto n = normals(scan, {}, {}, {}, nullptr, &stats);
  REQUIRE(n.size() == scan.size());
  // Against the sphere's own normals, oriented outward: the angles the method reaches.
  std::vector<double> degrees(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    degrees[i] = std::acos(std::clamp(n[i].dot(scan.point(i).normalized()), -1.0, 1.0)) * 180 / M_PI;
  std::sort(degrees.begin(), degrees.end());
  const double median = degrees[n.size() / 2], p99 = degrees[n.size() * 99 / 100], worst = degrees.back();
  MESSAGE("default normals on the sphere: median " << median << " deg, 99 % " << p99 << " deg, max "
                                                   << worst);
  // Measured: 0.240, 0.604 and 1.23 degrees (noise of 0.09 spacings); every normal outward.
  CHECK(median < 0.5);
  CHECK(p99 < 1.0);
  CHECK(worst < 2.0);

  const CurveResult c =
      curve_onto(scan, std::vector<Vec3>{{-1.2, 0, 0.1}, {1.2, 0, 0.1}}, {}, {.samples = 50});
  CHECK(c.projected.size() == 50);
  for (const Vec3& p : c.projected) CHECK(std::abs(p.norm() - 1.0) < 0.01);
  CHECK(c.curve.check().empty());
  CHECK_THROWS_AS(curve_onto(scan, std::vector<Vec3>{{1, 0, 0}, {1, 0, 0}}), std::invalid_argument);

  Cloud ring;
  for (int i = 0; i < 2000; ++i) {
    const double a = 2 * 3.14159265358979 * i / 2000;
    ring.push_point(10 * std::cos(a), 10 * std::sin(a), 0.0);
  }
  ContourOptions co;
  co.samples = 64;
  const ContourResult k = contour(ring, circle_points(Vec3::Zero(), 13.0, co.samples), {}, co);
  for (const Vec3& p : k.points) CHECK(std::abs(p.head<2>().norm() - 10.0) < 0.1);

  Cloud moved = scan;
  for (std::size_t i = 0; i < moved.size(); ++i) moved.x[i] += 0.01;
  const IcpResult r = register_clouds(moved, scan);
  CHECK(std::abs(r.transform(0, 3) + 0.01) < 2e-3);
  CHECK_THROWS_AS(thin(ring = Cloud{}), std::invalid_argument);
}
