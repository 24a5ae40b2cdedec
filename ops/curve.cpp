#include "ops/curve.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <unsupported/Eigen/Splines>

#include <algorithm>
#include <cmath>

namespace lsproj {

bool has_length(const std::vector<Vec3>& polyline) {
  return std::any_of(polyline.begin(), polyline.end(), [&](const Vec3& p) { return p != polyline.front(); });
}

std::vector<Vec3> sample_polyline(const std::vector<Vec3>& poly, std::size_t n, bool closed) {
  std::vector<Vec3> path = poly;
  if (closed && !poly.empty()) path.push_back(poly.front());
  std::vector<double> at(path.size(), 0.0);
  for (std::size_t i = 1; i < path.size(); ++i) at[i] = at[i - 1] + (path[i] - path[i - 1]).norm();
  std::vector<Vec3> out;
  if (path.empty()) return out;
  const double total = at.back();
  std::size_t seg = 1;
  for (std::size_t k = 0; k < n; ++k) {
    const double s = total * (closed  ? static_cast<double>(k) / static_cast<double>(n)
                              : n > 1 ? static_cast<double>(k) / static_cast<double>(n - 1)
                                      : 0.0);
    while (seg + 1 < path.size() && at[seg] < s) ++seg;
    if (path.size() == 1) {
      out.push_back(path[0]);
      continue;
    }
    const double len = at[seg] - at[seg - 1];
    const double t = len > 0 ? std::clamp((s - at[seg - 1]) / len, 0.0, 1.0) : 0.0;
    out.push_back(path[seg - 1] + t * (path[seg] - path[seg - 1]));
  }
  return out;
}

std::vector<Vec3> project_points(const CloudView& cloud, const std::vector<Vec3>& points,
                                 const EngineParams& params, const RunOptions& run,
                                 const SpatialIndex* index) {
  const auto r = project_queries(cloud, cloud_of(points).view(), params, std::nullopt, run, index);
  std::vector<Vec3> out;
  for (const auto& p : r) out.push_back(p.point);
  return out;
}

std::vector<Vec3> smooth_polyline(const std::vector<Vec3>& p, double lambda, bool closed) {
  const auto n = static_cast<Eigen::Index>(p.size());
  if (lambda <= 0 || n < 3) return p;
  // (I + lambda D^T D) x = p with D the second-difference operator: banded, symmetric positive definite.
  std::vector<Eigen::Triplet<double>> t;
  for (Eigen::Index i = 0; i < n; ++i) t.emplace_back(i, i, 1.0);
  const Eigen::Index rows = closed ? n : n - 2;
  for (Eigen::Index r = 0; r < rows; ++r) {
    const Eigen::Index idx[3] = {r % n, (r + 1) % n, (r + 2) % n};
    const double w[3] = {1.0, -2.0, 1.0};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) t.emplace_back(idx[a], idx[b], lambda * w[a] * w[b]);
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  Eigen::MatrixX3d rhs(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) rhs.row(i) = p[static_cast<std::size_t>(i)].transpose();
  const Eigen::MatrixX3d x = solver.solve(rhs);
  std::vector<Vec3> out(p.size());
  for (Eigen::Index i = 0; i < n; ++i) out[static_cast<std::size_t>(i)] = x.row(i).transpose();
  return out;
}

namespace {

// Closed: control points c solving (c_{i-1} + 4 c_i + c_{i+1}) / 6 = p_i cyclically (the uniform
// cubic B-spline at its knots), then wrapped into the standard form with 3 repeated controls.
BSplineCurve periodic_cubic(const std::vector<Vec3>& p) {
  const auto n = static_cast<Eigen::Index>(p.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixX3d rhs(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    A(i, (i + n - 1) % n) += 1.0 / 6;
    A(i, i) += 4.0 / 6;
    A(i, (i + 1) % n) += 1.0 / 6;
    rhs.row(i) = p[static_cast<std::size_t>(i)].transpose();
  }
  const Eigen::MatrixX3d c = A.partialPivLu().solve(rhs);
  BSplineCurve s;
  s.degree = 3;
  s.closed = true;
  // The control point of span i is centred on sample i: controls c_{n-1}, c_0, ..., c_{n-1}, c_0, c_1.
  for (Eigen::Index k = -1; k < n + 2; ++k) s.control.push_back(c.row((k + n) % n).transpose());
  for (Eigen::Index k = 0; k < static_cast<Eigen::Index>(s.control.size()) + 4; ++k)
    s.knots.push_back(static_cast<double>(k) - 3.0);
  // Domain [knots[3], knots[n + 3]] = [0, n]: sample i sits at u = i.
  return s;
}

}  // namespace

BSplineCurve interpolate_bspline(const std::vector<Vec3>& points, bool closed) {
  // Coincident points have no chord-length parameters: the curve is that point (degree 1, two
  // equal controls), which keeps the result a valid B-spline instead of NaNs.
  const bool one_point =
      std::all_of(points.begin(), points.end(), [&](const Vec3& p) { return p == points.front(); });
  if (points.size() < 2 || one_point) {
    BSplineCurve c;
    c.degree = 1;
    c.knots = {0, 0, 1, 1};
    c.control.assign(2, points.empty() ? Vec3::Zero() : points.front());
    return c;
  }
  if (closed && points.size() >= 3) return periodic_cubic(points);
  using Spline = Eigen::Spline<double, 3>;
  const auto n = static_cast<Eigen::Index>(points.size());
  Eigen::Matrix3Xd pts(3, n);
  for (Eigen::Index i = 0; i < n; ++i) pts.col(i) = points[static_cast<std::size_t>(i)];
  const int degree = static_cast<int>(std::min<Eigen::Index>(3, n - 1));
  Spline::KnotVectorType params;
  Eigen::ChordLengths(pts, params);
  const Spline s = Eigen::SplineFitting<Spline>::Interpolate(pts, degree, params);
  BSplineCurve c;
  c.degree = degree;
  for (Eigen::Index i = 0; i < s.knots().size(); ++i) c.knots.push_back(s.knots()(i));
  for (Eigen::Index i = 0; i < s.ctrls().cols(); ++i) c.control.push_back(s.ctrls().col(i));
  return c;
}

double max_distance_to_polyline(const std::vector<Vec3>& a, const std::vector<Vec3>& b, bool closed) {
  double worst = 0.0;
  const std::size_t segs = closed ? b.size() : b.size() - 1;
  for (const Vec3& p : a) {
    double best = b.empty() ? 0.0 : (p - b[0]).norm();
    for (std::size_t s = 0; s < segs && b.size() > 1; ++s) {
      const Vec3 &u = b[s], &v = b[(s + 1) % b.size()];
      const Vec3 d = v - u;
      const double len2 = d.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - u).dot(d) / len2, 0.0, 1.0) : 0.0;
      best = std::min(best, (p - (u + t * d)).norm());
    }
    worst = std::max(worst, best);
  }
  return worst;
}

CurveResult curve_through(const CloudView& cloud, std::vector<Vec3> samples, const EngineParams& params,
                          double smoothing, const RunOptions& run, const SpatialIndex* index) {
  CurveResult r;
  r.samples = std::move(samples);
  r.projected = project_points(cloud, r.samples, params, run, index);
  r.smoothed = smooth_polyline(r.projected, smoothing);
  r.curve = interpolate_bspline(r.smoothed);
  return r;
}

}  // namespace lsproj
