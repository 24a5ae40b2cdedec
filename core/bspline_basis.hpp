// B-spline basis functions and their derivatives (Piegl & Tiller, The NURBS Book, A2.1 and A2.3),
// and a surface's point with its first and second partial derivatives: what evaluation, surface
// fitting and the closest-point search share. Fixed-size arrays: no allocation per evaluation.
#pragma once

#include <lsproj/bspline.hpp>

#include <Eigen/Geometry>

#include <array>
#include <cstddef>
#include <span>

namespace lsproj {

inline constexpr int kMaxSurfaceDegree = 7;
using BasisRow = std::array<double, kMaxSurfaceDegree + 1>;

// The span k (degree <= k < count) with knots[k] <= t < knots[k + 1]; t at or past the domain's
// end falls in the last span.
std::size_t find_span(int degree, std::span<const double> knots, std::size_t count, double t);

// The degree + 1 non-zero basis functions at t of span `span` (index 0: function span - degree),
// and their derivatives up to `order` (<= 2): ders[k][j] is the k-th derivative of function j.
void basis_derivatives(int degree, std::span<const double> knots, std::size_t span, double t, int order,
                       std::array<BasisRow, 3>& ders);

// A surface point and its partial derivatives up to the second.
struct SurfaceJet {
  Vec3 s, su, sv, suu, suv, svv;
};
// order 0: s only; 1: s, su, sv; 2: all. (u, v) are clamped to the domain.
SurfaceJet surface_jet(const BSplineSurface& surface, double u, double v, int order = 2);

}  // namespace lsproj
