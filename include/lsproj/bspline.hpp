// B-spline curves: the curve type that curve and contour return and that the curve reader fills.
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

}  // namespace lsproj
