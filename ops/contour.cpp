#include "ops/contour.hpp"

#include <cmath>
#include <numbers>

namespace lsproj {

std::vector<Vec3> circle_points(const Vec3& centre, double radius, std::size_t n) {
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n);
    out.push_back(centre + radius * Vec3(std::cos(a), std::sin(a), 0.0));
  }
  return out;
}

ContourResult fit_contour(const CloudView& cloud, const std::vector<Vec3>& start, const EngineParams& params,
                          const ContourOptions& options, const RunOptions& run, const SpatialIndex* index) {
  ContourResult r;
  r.start = sample_polyline(start, options.samples, true);
  r.points = r.start;
  while (r.rounds < options.max_rounds) {
    ++r.rounds;
    const auto projected = project_points(cloud, r.points, params, run, index);
    // Re-spacing by arc length keeps the samples from bunching where the cloud pulls them together.
    auto next = sample_polyline(smooth_polyline(projected, options.smoothing, true), options.samples, true);
    const double change = max_distance_to_polyline(next, r.points, true);
    r.changes.push_back(change);
    r.points = std::move(next);
    if (change < options.tolerance) {
      r.converged = true;
      break;
    }
  }
  r.curve = interpolate_bspline(r.points, true);
  return r;
}

}  // namespace lsproj
