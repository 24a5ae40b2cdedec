// Curves onto clouds (spec §5.3) and their B-splines: sampling, LSP projection of the samples,
// smoothing of the projected polyline (least-squares fairing), and B-spline interpolation (open
// curves by Eigen's SplineFitting, closed ones as uniform periodic cubics).
#pragma once

#include <lsproj/bspline.hpp>
#include <lsproj/cloud.hpp>
#include <lsproj/operations.hpp>
#include "engine/index.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"

#include <vector>

namespace lsproj {

// Whether a polyline has non-zero length (two distinct points), as sampling it needs.
bool has_length(const std::vector<Vec3>& polyline);
// n points evenly spread by arc length along a polyline (both ends included), n >= 2.
std::vector<Vec3> sample_polyline(const std::vector<Vec3>& polyline, std::size_t n, bool closed = false);

// Each point LSP-projected onto the cloud (through the fast path over `index` when given).
std::vector<Vec3> project_points(const CloudView& cloud, const std::vector<Vec3>& points,
                                 const EngineParams& params, const RunOptions& run,
                                 const SpatialIndex* index = nullptr);

// Smoothing of a projected polyline after Azariadis & Sapidis: the points x minimising
// sum |x_i - p_i|^2 + lambda sum |x_{i-1} - 2 x_i + x_{i+1}|^2 (cyclic when closed); lambda = 0 is p.
std::vector<Vec3> smooth_polyline(const std::vector<Vec3>& points, double lambda, bool closed = false);

// Interpolating cubic (or lower, for few points) B-spline through the points: chord-length
// parameters and averaged knots when open; a uniform periodic cubic when closed. Points that all
// coincide give the constant curve (degree 1).
BSplineCurve interpolate_bspline(const std::vector<Vec3>& points, bool closed = false);

// The samples of a curve LSP-projected onto the cloud, smoothed by `smoothing` and interpolated
// (the curve operation after sampling; <lsproj/operations.hpp>).
CurveResult curve_through(const CloudView& cloud, std::vector<Vec3> samples, const EngineParams& params,
                          double smoothing, const RunOptions& run, const SpatialIndex* index = nullptr);

// Largest distance from a point of `a` to the polyline `b` (closed: with its last segment back).
double max_distance_to_polyline(const std::vector<Vec3>& a, const std::vector<Vec3>& b, bool closed);

}  // namespace lsproj
