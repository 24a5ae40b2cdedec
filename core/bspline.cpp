#include <lsproj/bspline.hpp>

#include "core/bspline_basis.hpp"

#include <algorithm>
#include <cmath>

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

namespace lsproj {

std::size_t find_span(int degree, std::span<const double> knots, std::size_t count, double t) {
  const auto p = static_cast<std::size_t>(degree);
  if (t >= knots[count]) return count - 1;
  if (t <= knots[p]) return p;
  const auto it = std::upper_bound(knots.begin() + static_cast<std::ptrdiff_t>(p),
                                   knots.begin() + static_cast<std::ptrdiff_t>(count) + 1, t);
  return std::clamp<std::size_t>(static_cast<std::size_t>(it - knots.begin()) - 1, p, count - 1);
}

void basis_derivatives(int p, std::span<const double> U, std::size_t span, double t, int order,
                       std::array<BasisRow, 3>& ders) {
  // ndu holds the basis functions (upper triangle) and the knot differences (lower triangle).
  double ndu[kMaxSurfaceDegree + 1][kMaxSurfaceDegree + 1];
  double left[kMaxSurfaceDegree + 1], right[kMaxSurfaceDegree + 1];
  ndu[0][0] = 1.0;
  for (int j = 1; j <= p; ++j) {
    left[j] = t - U[span + 1 - static_cast<std::size_t>(j)];
    right[j] = U[span + static_cast<std::size_t>(j)] - t;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      ndu[j][r] = right[r + 1] + left[j - r];
      const double temp = ndu[r][j - 1] / ndu[j][r];
      ndu[r][j] = saved + right[r + 1] * temp;
      saved = left[j - r] * temp;
    }
    ndu[j][j] = saved;
  }
  for (auto& row : ders) row.fill(0.0);
  for (int j = 0; j <= p; ++j) ders[0][static_cast<std::size_t>(j)] = ndu[j][p];
  if (order == 1 && p >= 1) {
    // The first derivative directly from the degree p - 1 functions (the general loop below, unrolled for k =
    // 1).
    for (int r = 0; r <= p; ++r) {
      double d = 0.0;
      if (r >= 1) d += ndu[r - 1][p - 1] / ndu[p][r - 1];
      if (r <= p - 1) d -= ndu[r][p - 1] / ndu[p][r];
      ders[1][static_cast<std::size_t>(r)] = p * d;
    }
    return;
  }
  const int nd = std::min(order, p);
  double a[2][kMaxSurfaceDegree + 1];
  for (int r = 0; r <= p; ++r) {
    int s1 = 0, s2 = 1;
    a[0][0] = 1.0;
    for (int k = 1; k <= nd; ++k) {
      double d = 0.0;
      const int rk = r - k, pk = p - k;
      if (r >= k) {
        a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
        d = a[s2][0] * ndu[rk][pk];
      }
      const int j1 = rk >= -1 ? 1 : -rk;
      const int j2 = r - 1 <= pk ? k - 1 : p - r;
      for (int j = j1; j <= j2; ++j) {
        a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j];
        d += a[s2][j] * ndu[rk + j][pk];
      }
      if (r <= pk) {
        a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
        d += a[s2][k] * ndu[r][pk];
      }
      ders[static_cast<std::size_t>(k)][static_cast<std::size_t>(r)] = d;
      std::swap(s1, s2);
    }
  }
  double factor = p;
  for (int k = 1; k <= nd; ++k) {
    for (int j = 0; j <= p; ++j) ders[static_cast<std::size_t>(k)][static_cast<std::size_t>(j)] *= factor;
    factor *= p - k;
  }
}

SurfaceJet surface_jet(const BSplineSurface& s, double u, double v, int order) {
  u = std::clamp(u, s.knots_u[static_cast<std::size_t>(s.degree_u)], s.knots_u[s.count_u]);
  v = std::clamp(v, s.knots_v[static_cast<std::size_t>(s.degree_v)], s.knots_v[s.count_v]);
  const std::size_t su = find_span(s.degree_u, s.knots_u, s.count_u, u);
  const std::size_t sv = find_span(s.degree_v, s.knots_v, s.count_v, v);
  std::array<BasisRow, 3> bu, bv;
  basis_derivatives(s.degree_u, s.knots_u, su, u, order, bu);
  basis_derivatives(s.degree_v, s.knots_v, sv, v, order, bv);
  SurfaceJet jet{Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  const auto p = static_cast<std::size_t>(s.degree_u), q = static_cast<std::size_t>(s.degree_v);
  for (std::size_t a = 0; a <= p; ++a) {
    // The row's sums over v first: 3 per derivative order in v.
    Vec3 r0 = Vec3::Zero(), r1 = Vec3::Zero(), r2 = Vec3::Zero();
    for (std::size_t b = 0; b <= q; ++b) {
      const Vec3& c = s.pole(su - p + a, sv - q + b);
      r0 += bv[0][b] * c;
      r1 += bv[1][b] * c;
      r2 += bv[2][b] * c;
    }
    jet.s += bu[0][a] * r0;
    jet.su += bu[1][a] * r0;
    jet.sv += bu[0][a] * r1;
    jet.suu += bu[2][a] * r0;
    jet.suv += bu[1][a] * r1;
    jet.svv += bu[0][a] * r2;
  }
  return jet;
}

Vec3 BSplineSurface::at(double u, double v) const {
  return surface_jet(*this, u, v, 0).s;
}

std::string BSplineSurface::check() const {
  for (int d : {degree_u, degree_v})
    if (d < 1 || d > kMaxSurfaceDegree) return "degrees must be 1.." + std::to_string(kMaxSurfaceDegree);
  if (count_u < static_cast<std::size_t>(degree_u) + 1 || count_v < static_cast<std::size_t>(degree_v) + 1)
    return "a surface needs more control points than its degree in each direction";
  if (control.size() != count_u * count_v)
    return "expected " + std::to_string(count_u * count_v) + " control points, found " +
           std::to_string(control.size());
  const auto knots_ok = [](const std::vector<double>& k, std::size_t count, int degree) {
    if (k.size() != count + static_cast<std::size_t>(degree) + 1) return false;
    for (std::size_t i = 0; i < k.size(); ++i)
      if (!std::isfinite(k[i]) || (i && k[i] < k[i - 1])) return false;
    return k[count] > k[static_cast<std::size_t>(degree)];
  };
  if (!knots_ok(knots_u, count_u, degree_u))
    return "the u knots must be count_u + degree_u + 1 non-decreasing numbers";
  if (!knots_ok(knots_v, count_v, degree_v))
    return "the v knots must be count_v + degree_v + 1 non-decreasing numbers";
  for (std::size_t i = 0; i < control.size(); ++i)
    if (!control[i].allFinite()) return "control point " + std::to_string(i) + " is not finite";
  return "";
}

namespace {

std::vector<double> clamped_knots(int degree, std::size_t count) {
  const auto p = static_cast<std::size_t>(degree);
  const std::size_t spans = count - p;
  std::vector<double> k(count + p + 1, 0.0);
  for (std::size_t i = 0; i <= spans; ++i) k[p + i] = static_cast<double>(i) / static_cast<double>(spans);
  for (std::size_t i = count; i < k.size(); ++i) k[i] = 1.0;
  return k;
}

}  // namespace

BSplineSurface clamped_surface(int degree_u, int degree_v, std::size_t count_u, std::size_t count_v) {
  BSplineSurface s;
  s.degree_u = degree_u;
  s.degree_v = degree_v;
  s.count_u = count_u;
  s.count_v = count_v;
  s.knots_u = clamped_knots(degree_u, count_u);
  s.knots_v = clamped_knots(degree_v, count_v);
  s.control.assign(count_u * count_v, Vec3::Zero());
  return s;
}

}  // namespace lsproj
