// Contours of images (spec §5.4): a closed curve, started as a circle, is LSP-projected onto a
// 2-D cloud (thresholded pixels) again and again, smoothed and re-spaced each round, until it
// moves less than a tolerance; the result is a closed cubic B-spline.
#pragma once

#include "ops/curve.hpp"

namespace lsproj {

struct ContourOptions {
  std::size_t samples = 128;  // points along the curve
  double smoothing = 1.0;     // lambda of smooth_polyline, each round
  double tolerance = 0.01;    // stop when no point moved farther than this from the previous curve
  int max_rounds = 200;
};

struct ContourResult {
  std::vector<Vec3> start, points;  // the initial curve and the final one, as closed polylines
  BSplineCurve curve;               // closed cubic through `points`
  int rounds = 0;
  bool converged = false;
  std::vector<double> changes;      // per round: the farthest a point moved from the previous curve
};

// n points of the circle about centre (in the z = centre.z plane), counter-clockwise from +x.
std::vector<Vec3> circle_points(const Vec3& centre, double radius, std::size_t n);

ContourResult fit_contour(const CloudView& cloud, const std::vector<Vec3>& start, const ResolvedParams& params,
                          const ContourOptions& options, const RunOptions& run, const SpatialIndex* index = nullptr);

}  // namespace lsproj
