// B-spline curves as JSON: {"degree": 3, "knots": [...], "control_points": [[x, y, z], ...],
// "closed": false} — the curve input of `lsproj curve` and the curve output of curve and contour —
// and B-spline surfaces (the patch file of `lsproj surface`).
#pragma once

#include <lsproj/bspline.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace lsproj::io {

// Reads and checks a curve file (2-D control points get z = 0); InputError names the key or byte.
BSplineCurve read_bspline(const std::string& path);

nlohmann::ordered_json bspline_json(const BSplineCurve& c);

// A B-spline surface as JSON: {"degree_u", "degree_v", "knots_u", "knots_v", "control_points": count_u
// rows of count_v [x, y, z]} (the surface command's patch file, with its report beside these keys).
nlohmann::ordered_json surface_json(const BSplineSurface& s);
// Reads and checks the surface keys of a patch file; InputError names the key.
BSplineSurface read_surface(const std::string& path);
nlohmann::ordered_json points_json(const std::vector<Vec3>& points);

}  // namespace lsproj::io
