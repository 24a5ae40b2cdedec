// B-splines: the curve type that curve and contour return and that the curve reader fills, and the
// tensor-product surface that surface fitting returns.
#pragma once

#include <lsproj/cloud.hpp>

#include <string>
#include <vector>

namespace lsproj {

// A B-spline curve in the standard (non-periodic) form: control.size() + degree + 1 knots, domain
// [knots[degree], knots[control.size()]]. A closed curve repeats its first `degree` control points.
struct BSplineCurve {
  int degree = 3;
  std::vector<double> knots;
  std::vector<Vec3> control;
  bool closed = false;
  double first() const { return knots[static_cast<std::size_t>(degree)]; }
  double last() const { return knots[control.size()]; }
  Vec3 at(double u) const;  // de Boor; u clamped to the domain
  // An empty string when valid, else what is wrong (degree, knot count and order, finiteness).
  std::string check() const;
};

// n points of the curve at parameters evenly spread over its domain (closed: the end excluded).
std::vector<Vec3> sample_curve(const BSplineCurve& c, std::size_t n);

// A tensor-product B-spline surface: count_u x count_v control points (row i, column j at
// control[i * count_v + j]), count_u + degree_u + 1 knots in u and count_v + degree_v + 1 in v.
// Surface fitting clamps the knots (full multiplicity at the ends) over the domain [0, 1]^2.
struct BSplineSurface {
  int degree_u = 3, degree_v = 3;
  std::size_t count_u = 0, count_v = 0;
  std::vector<double> knots_u, knots_v;
  std::vector<Vec3> control;
  Vec3& pole(std::size_t i, std::size_t j) { return control[i * count_v + j]; }
  const Vec3& pole(std::size_t i, std::size_t j) const { return control[i * count_v + j]; }
  Vec3 at(double u, double v) const;  // (u, v) clamped to the domain
  // An empty string when valid, else what is wrong (degrees, counts, knot order, finiteness).
  std::string check() const;
};

// The surface with count_u x count_v control points at the origin and clamped uniform knots on [0, 1].
BSplineSurface clamped_surface(int degree_u, int degree_v, std::size_t count_u, std::size_t count_v);

}  // namespace lsproj
