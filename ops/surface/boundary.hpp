// The boundary of a patch: a closed polyline, topologically a rectangle, checked (closed, not
// self-intersecting, four distinct corners), cut at its corners into four sides fitted as B-splines,
// and the bilinearly blended Coons patch of those sides (docs/surface.md).
#pragma once

#include <lsproj/bspline.hpp>

#include <array>
#include <vector>

namespace lsproj {

struct PatchBoundary {
  std::vector<Vec3> polyline;          // as given, without a repeated closing point
  std::array<std::size_t, 4> corners;  // indices into polyline, in its order
  // Bottom (v = 0, corner 0 to 1), right (u = 1, corner 1 to 2), top (v = 1, corner 3 to 2) and left
  // (u = 0, corner 0 to 3), each parameterized by arc length over its domain.
  std::array<BSplineCurve, 4> sides;
  std::array<double, 4> lengths;  // of the sides' polylines
};

// Throws std::invalid_argument saying what is wrong: fewer than 4 points, open, self-intersecting,
// not 4 corners, corners out of range, repeated or out of the polyline's order. `corners` empty:
// sharpest_corners.
PatchBoundary patch_boundary(const std::vector<Vec3>& polyline, const std::vector<std::size_t>& corners);

// The four vertices of sharpest turn (each turn measured over a fiftieth of the perimeter), at
// least a 25th of the perimeter apart (their windows do not overlap), in the polyline's order; throws where
// fewer than 4 turn by 30 degrees or more (a smooth outline has no corners to choose).
std::array<std::size_t, 4> sharpest_corners(const std::vector<Vec3>& closed_polyline);

// The Coons patch at (u, v) in [0, 1]^2: the sides blended linearly (cubic Hermite blending would
// make the parameterization degenerate at the sides: its derivative across them vanishes).
Vec3 coons_point(const PatchBoundary& b, double u, double v);

}  // namespace lsproj
