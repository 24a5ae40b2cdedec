// B-spline curves as JSON: {"degree": 3, "knots": [...], "control_points": [[x, y, z], ...],
// "closed": false} — the curve input of `lsproj curve` and the curve output of curve and contour.
#pragma once

#include <lsproj/bspline.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace lsproj::io {

// Reads and checks a curve file (2-D control points get z = 0); InputError names the key or byte.
BSplineCurve read_bspline(const std::string& path);

nlohmann::ordered_json bspline_json(const BSplineCurve& c);
nlohmann::ordered_json points_json(const std::vector<Vec3>& points);

}  // namespace lsproj::io
