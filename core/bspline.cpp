#include <lsproj/bspline.hpp>

#include <algorithm>

namespace lsproj {

Vec3 BSplineCurve::at(double u) const {
  const int p = degree;
  const std::size_t n = control.size();
  u = std::clamp(u, first(), last());
  // The span k with knots[k] <= u < knots[k + 1], k in [p, n - 1].
  std::size_t k = static_cast<std::size_t>(
                      std::upper_bound(knots.begin() + p, knots.begin() + static_cast<std::ptrdiff_t>(n), u) -
                      knots.begin()) -
                  1;
  k = std::clamp<std::size_t>(k, static_cast<std::size_t>(p), n - 1);
  std::vector<Vec3> d(static_cast<std::size_t>(p) + 1);
  for (int j = 0; j <= p; ++j)
    d[static_cast<std::size_t>(j)] = control[k - static_cast<std::size_t>(p) + static_cast<std::size_t>(j)];
  for (int r = 1; r <= p; ++r)
    for (int j = p; j >= r; --j) {
      const std::size_t i = k - static_cast<std::size_t>(p) + static_cast<std::size_t>(j);
      const double den = knots[i + static_cast<std::size_t>(p - r) + 1] - knots[i];
      const double a = den > 0 ? (u - knots[i]) / den : 0.0;
      d[static_cast<std::size_t>(j)] =
          (1 - a) * d[static_cast<std::size_t>(j) - 1] + a * d[static_cast<std::size_t>(j)];
    }
  return d[static_cast<std::size_t>(p)];
}

std::string BSplineCurve::check() const {
  if (degree < 1 || degree > 10) return "degree must be 1..10";
  if (control.size() < static_cast<std::size_t>(degree) + 1)
    return "a degree-" + std::to_string(degree) + " curve needs at least " + std::to_string(degree + 1) +
           " control points";
  if (knots.size() != control.size() + static_cast<std::size_t>(degree) + 1)
    return "expected " + std::to_string(control.size() + degree + 1) +
           " knots (control points + degree + 1), found " + std::to_string(knots.size());
  for (std::size_t i = 0; i < knots.size(); ++i) {
    if (!std::isfinite(knots[i])) return "knot " + std::to_string(i) + " is not finite";
    if (i && knots[i] < knots[i - 1]) return "knots decrease at " + std::to_string(i);
  }
  if (!(last() > first())) return "the knot vector spans an empty domain";
  for (std::size_t i = 0; i < control.size(); ++i)
    if (!control[i].allFinite()) return "control point " + std::to_string(i) + " is not finite";
  return "";
}

std::vector<Vec3> sample_curve(const BSplineCurve& c, std::size_t n) {
  std::vector<Vec3> out;
  const double a = c.first(), b = c.last();
  for (std::size_t i = 0; i < n; ++i) {
    const double t = c.closed ? static_cast<double>(i) / static_cast<double>(n)
                     : n > 1  ? static_cast<double>(i) / static_cast<double>(n - 1)
                              : 0.0;
    out.push_back(c.at(a + t * (b - a)));
  }
  return out;
}

}  // namespace lsproj
