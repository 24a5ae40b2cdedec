// Contours of images (spec §5.4): a closed curve, started as a circle, is LSP-projected onto a
// 2-D cloud (thresholded pixels) again and again, smoothed and re-spaced each round, until it
// moves less than a tolerance; the result is a closed cubic B-spline.
#pragma once

#include "ops/curve.hpp"

#include <lsproj/operations.hpp>

namespace lsproj {

ContourResult fit_contour(const CloudView& cloud, const std::vector<Vec3>& start, const EngineParams& params,
                          const ContourOptions& options, const RunOptions& run,
                          const SpatialIndex* index = nullptr);

}  // namespace lsproj
