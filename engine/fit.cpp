#include "engine/fit.hpp"

#include "engine/select.hpp"
#include "kernels/weights.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace lsproj {

const char* name_of(Fit f) {
  return f == Fit::quadric ? "quadric" : "mean";
}

std::optional<Fit> parse_fit(std::string_view name) {
  if (name == "mean") return Fit::mean;
  if (name == "quadric") return Fit::quadric;
  return std::nullopt;
}

const char* name_of(FittedSurface s) {
  switch (s) {
    case FittedSurface::mean:
      return "mean";
    case FittedSurface::plane:
      return "plane";
    case FittedSurface::quadric:
      return "quadric";
  }
  return "?";
}

namespace {

// A quadric has 6 coefficients; below this many effective points (c0^2 / sum alpha^2) its fit
// follows the noise (a query 3 h off a noisy cylinder landed 2.5 noise deviations off it at 20),
// and the plane (3 coefficients) is the better estimate.
constexpr double kMinEffectivePoints = 24;
// Middle over largest eigenvalue of the set's covariance below which the set is a line (or a point).
constexpr double kCollinear = 1e-12;
// Smallest over largest below which the set lies in one plane within rounding: with the query in
// that plane too, the cloud is 2-D (an image, a section), where a height over the plane says
// nothing; such sets keep the mean.
constexpr double kCoplanar = 1e-24;
// Reciprocal condition of the quadric's normal equations (in the frame scaled to unit spread) below
// which the points do not determine a quadric (a ring of points, two lines).
constexpr double kMinRcond = 1e-10;
// A fit is kept where its residual variance is at most the cloud's reference times
// 1 + kResidualTolerance x sqrt(2 / n_eff): that many standard deviations of a chi-square mean
// square over n_eff points (docs/fit.md, "Per-point scale").
constexpr double kResidualTolerance = 3.0;
// A set grown past its core is kept where its residual variance is within that many standard
// deviations of the reference: tighter than the scales' test, since the core is the safe choice.
constexpr double kGrownSetTolerance = 1.0;
// The mean normal factor of the core's points at or above which the surface counts as flat about
// q, where alone the whole of a grown set is fitted first (FitScales::whole_where_flat).
constexpr double kFlatCore = 0.9;
constexpr int kNewtonSteps = 32;
constexpr double kNewtonTolerance = 1e-14;  // in units of the set's spread
// The fit is trusted where it has data: the projection must lie within the set's radius in the
// frame. A plane, which has no curvature, also needs q within that radius of it: a query farther
// off moves its foot across the patch, where the plane leaves the surface (on a noisy wave, queries
// 4 h above 20-point patches landed 10 noise deviations off): such queries keep the mean.
constexpr double kReach = 1.0;
constexpr double kOrigin[3] = {0.0, 0.0, 0.0};  // q, in a set's columns (offsets from q)

// The set's weighted PCA frame: centre mu (relative to q), axes u, v (tangent, decreasing spread)
// and w (normal), and the spread s = sqrt of the largest eigenvalue.
struct Frame {
  Vec3 mu = Vec3::Zero(), u = Vec3::UnitX(), v = Vec3::UnitY(), w = Vec3::UnitZ();
  double s = 0.0;
  double n_eff = 0.0;
  double var_w = 0.0;   // the set's weighted variance along w
  bool planar = false;  // spans a plane that q is not in: u, v, w are defined
};

Frame weighted_frame(const FitSet& set) {
  Frame f;
  const kernels::SetSums sums = kernels::set_sums(set);
  const double c0 = sums.c0, extent = sums.extent;
  if (!(c0 > 0.0) || !(extent > 0.0) || !std::isfinite(extent)) return f;
  f.mu = Vec3(sums.c[0], sums.c[1], sums.c[2]) / c0;
  f.n_eff = c0 * c0 / sums.a2;
  // The covariance of the offsets in units of their extent: squares of 1e-200 or 1e200 stay in range.
  const double centre[3] = {f.mu.x(), f.mu.y(), f.mu.z()};
  const kernels::SpreadSums spread = kernels::spread_sums(set, centre, 1.0 / extent);
  Eigen::Matrix3d cov;
  cov << spread.m[0], spread.m[1], spread.m[2], spread.m[1], spread.m[3], spread.m[4], spread.m[2],
      spread.m[4], spread.m[5];
  cov /= c0;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Vec3 lambda = eig.eigenvalues();  // ascending
  if (!(lambda[2] > 0.0) || !(lambda[1] > kCollinear * lambda[2])) return f;
  f.w = eig.eigenvectors().col(0);
  f.var_w = std::max(lambda[0], 0.0) * extent * extent;
  f.s = std::sqrt(lambda[2]) * extent;
  if (lambda[0] <= kCoplanar * lambda[2] && std::abs(f.mu.dot(f.w)) <= 1e-12 * f.s) return f;
  f.v = eig.eigenvectors().col(1);
  f.u = eig.eigenvectors().col(2);
  f.planar = true;
  return f;
}

// Height z = k0 + k1 x + k2 y + k3 x^2 + k4 x y + k5 y^2 over the frame's scaled tangent coordinates.
struct Quadric {
  double k[6] = {0, 0, 0, 0, 0, 0};
  double z(double x, double y) const {
    return k[0] + k[1] * x + k[2] * y + k[3] * x * x + k[4] * x * y + k[5] * y * y;
  }
  double zx(double x, double y) const { return k[1] + 2 * k[3] * x + k[4] * y; }
  double zy(double x, double y) const { return k[2] + k[4] * x + 2 * k[5] * y; }
};

// The weighted moments of the set in the frame (scaled to unit spread) that the quadric's normal
// equations read (kernels::HeightSums), and the largest tangent distance from the centre.
struct FrameMoments {
  kernels::HeightSums sums;
  double radius = 0.0;
};

FrameMoments frame_moments(const FitSet& set, const Frame& f) {
  const double centre[3] = {f.mu.x(), f.mu.y(), f.mu.z()};
  const double axes[9] = {f.u.x(), f.u.y(), f.u.z(), f.v.x(), f.v.y(), f.v.z(), f.w.x(), f.w.y(), f.w.z()};
  FrameMoments m;
  m.sums = kernels::height_sums(set, centre, 1.0 / f.s, axes);
  m.radius = std::sqrt(m.sums.r2);
  return m;
}

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// Whether the normal matrix is well enough conditioned: Eigen's estimate of its reciprocal 1-norm
// condition number above kMinRcond. That estimate takes about ten triangular solves; it is at least
// 1 / (|A|_1 |L^-T|_1 |L^-1|_1) with A = L L^T (the estimator's norm of A^-1 is a lower bound of the
// true one, which that product bounds from above), a bound that one inversion of the 6 x 6 factor
// gives: where the bound clears kMinRcond, the estimate does too, and is not needed.
bool well_conditioned(const Mat6& normal, const Eigen::LLT<Mat6>& llt) {
  const double norm_a = normal.cwiseAbs().colwise().sum().maxCoeff();
  const Mat6 inv_l = llt.matrixL().solve(Mat6::Identity());
  const double norm_inv_l = inv_l.cwiseAbs().colwise().sum().maxCoeff();   // |L^-1|_1
  const double norm_inv_lt = inv_l.cwiseAbs().rowwise().sum().maxCoeff();  // |L^-T|_1 = |L^-1|_inf
  const double lower = 1.0 / (norm_a * norm_inv_l * norm_inv_lt);
  if (lower > kMinRcond * (1 + 1e-6)) return true;  // the pad covers the bound's own rounding
  return llt.rcond() > kMinRcond;
}

// Solves the quadric's normal equations; false where they are ill-conditioned.
bool fit_quadric(const FrameMoments& m, Quadric& out) {
  // Entry (i, j) is the moment of phi_i phi_j, phi = (1, x, y, xx, xy, yy): an index into s.
  static constexpr int kEntry[6][6] = {{0, 1, 2, 3, 4, 5},    {1, 3, 4, 6, 7, 8},    {2, 4, 5, 7, 8, 9},
                                       {3, 6, 7, 10, 11, 12}, {4, 7, 8, 11, 12, 13}, {5, 8, 9, 12, 13, 14}};
  Mat6 normal;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) normal(i, j) = m.sums.s[kEntry[i][j]];
  const Vec6 rhs = Eigen::Map<const Vec6>(m.sums.t);
  const Eigen::LLT<Mat6> llt(normal);
  if (llt.info() != Eigen::Success || !well_conditioned(normal, llt)) return false;
  const Vec6 k = llt.solve(rhs);
  if (!k.allFinite()) return false;
  for (int i = 0; i < 6; ++i) out.k[i] = k[i];
  return true;
}

// The noise variance the fit's residuals estimate: their weighted mean square, sum a r^2 / c0 with
// sum a r^2 = sum a z^2 - k . t at the least-squares solution (sum a z^2 = c0 x the set's variance
// along w), over 1 - 6 / n_eff for the six fitted coefficients.
double residual_variance(const Frame& f, const FrameMoments& m, const Quadric& qd) {
  double explained = 0.0;  // k . t, in units of the spread
  for (int i = 0; i < 6; ++i) explained += qd.k[i] * m.sums.t[i];
  const double mean_square = std::max(0.0, f.var_w - f.s * f.s * explained / m.sums.s[0]);
  return mean_square / (1.0 - 6.0 / f.n_eff);
}

// Closest point of the quadric's surface to (x0, y0, z0): Newton on the squared distance over
// (x, y), with the Gauss-Newton step where the Hessian is not positive definite.
bool closest_point(const Quadric& qd, double x0, double y0, double z0, double& x, double& y) {
  x = x0;
  y = y0;
  for (int it = 0; it < kNewtonSteps; ++it) {
    const double r = qd.z(x, y) - z0, fx = qd.zx(x, y), fy = qd.zy(x, y);
    const double g0 = (x - x0) + r * fx, g1 = (y - y0) + r * fy;
    double h00 = 1 + fx * fx + r * 2 * qd.k[3], h01 = fx * fy + r * qd.k[4],
           h11 = 1 + fy * fy + r * 2 * qd.k[5];
    if (!(h00 > 0.0 && h00 * h11 - h01 * h01 > 0.0)) {
      h00 = 1 + fx * fx;
      h01 = fx * fy;
      h11 = 1 + fy * fy;
    }
    const double det = h00 * h11 - h01 * h01;
    const double sx = -(h11 * g0 - h01 * g1) / det, sy = -(h00 * g1 - h01 * g0) / det;
    x += sx;
    y += sy;
    if (!(std::isfinite(x) && std::isfinite(y))) return false;
    if (std::abs(sx) + std::abs(sy) < kNewtonTolerance * (1.0 + std::abs(x) + std::abs(y))) return true;
  }
  return true;  // the last iterate: Newton has stalled within rounding
}

// The nearest root t of a t^2 + b t + c = 0 (false where there is none).
bool nearest_root(double a, double b, double c, double& t) {
  const double scale = std::max({std::abs(a), std::abs(b), std::abs(c)});
  if (!(scale > 0.0)) return false;
  if (std::abs(a) <= 1e-14 * scale) {
    if (b == 0.0) return false;
    t = -c / b;
    return true;
  }
  const double disc = b * b - 4 * a * c;
  if (disc < 0.0) return false;
  const double qv = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  const double t1 = qv / a;
  const double t2 = qv != 0.0 ? c / qv : t1;
  t = std::abs(t1) <= std::abs(t2) ? t1 : t2;
  return std::isfinite(t);
}

// Orients an LSP normal from q towards the point (offset o from q); where o has no component along
// it, the largest component is made positive so the sign does not depend on rounding.
Vec3 oriented(Vec3 n, const Vec3& o) {
  const double along = n.dot(o);
  if (along < 0.0) return -n;
  if (along == 0.0) {
    int k = 0;
    n.cwiseAbs().maxCoeff(&k);
    if (n[k] < 0.0) return -n;
  }
  return n;
}

SurfaceProjection lsp_on(const Vec3& q, const Vec3& offset, const Vec3& normal, FittedSurface surface) {
  SurfaceProjection out;
  out.normal = oriented(normal, offset);
  out.point = q + offset;
  out.t = out.normal.dot(offset);
  out.surface = surface;
  return out;
}

SurfaceProjection dp_on(const Vec3& q, const Vec3& dir, double t, FittedSurface surface) {
  SurfaceProjection out;
  out.normal = dir;
  out.t = t;
  out.point = q + t * dir;
  out.surface = surface;
  return out;
}

SurfaceProjection mean_projection(const Vec3& q, const Vec3* dir, const Vec3& mean_point) {
  const Vec3 m = mean_point - q;
  if (dir) return dp_on(q, *dir, m.dot(*dir), FittedSurface::mean);
  SurfaceProjection out;
  out.point = mean_point;
  out.t = m.norm();
  out.normal = out.t > 0.0 ? Vec3(m / out.t) : Vec3::Zero();
  out.surface = FittedSurface::mean;
  return out;
}

// q in the frame, in units of the spread.
struct Local {
  double x, y, z;
};
Local local_query(const Frame& f) {
  const Vec3 ql = -f.mu / f.s;
  return {ql.dot(f.u), ql.dot(f.v), ql.dot(f.w)};
}

// The fitted plane (through the centre, normal w). Where q's projection onto it leaves the set,
// the plane is extrapolated (a far query amplifies the normal's error by its distance): the mean.
SurfaceProjection plane_projection(const Frame& f, double reach, const Vec3& q, const Vec3* dir,
                                   const Vec3& mean_point) {
  const Local ql = local_query(f);
  const double h = f.mu.dot(f.w);  // the plane's signed distance from q along w
  if (!dir) {
    if (std::hypot(ql.x, ql.y) > reach) return mean_projection(q, dir, mean_point);
    return lsp_on(q, h * f.w, f.w, FittedSurface::plane);
  }
  const double along = dir->dot(f.w);
  if (std::abs(along) <= 1e-12) return mean_projection(q, dir, mean_point);  // parallel to the plane
  const double t = h / along / f.s;
  if (std::hypot(ql.x + t * dir->dot(f.u), ql.y + t * dir->dot(f.v)) > reach)
    return mean_projection(q, dir, mean_point);
  return dp_on(q, *dir, t * f.s, FittedSurface::plane);
}

}  // namespace

SurfaceProjection project_onto_quadric(const FitSet& set, const Vec3& q, const Vec3* dir,
                                       const Vec3& mean_point) {
  const Frame f = weighted_frame(set);
  if (!f.planar || f.n_eff < 3.0) return mean_projection(q, dir, mean_point);
  const FrameMoments moments = frame_moments(set, f);
  const double reach = kReach * moments.radius;
  Quadric qd;
  if (f.n_eff < kMinEffectivePoints || !fit_quadric(moments, qd)) {
    if (std::abs(local_query(f).z) > reach) return mean_projection(q, dir, mean_point);
    return plane_projection(f, reach, q, dir, mean_point);
  }
  const auto with_residual = [&](SurfaceProjection r) {
    r.n_eff = f.n_eff;
    r.residual = residual_variance(f, moments, qd);
    return r;
  };
  const Local ql = local_query(f);
  const auto to_offset = [&](double x, double y) {
    return f.mu + f.s * (x * f.u + y * f.v + qd.z(x, y) * f.w);
  };
  const auto normal_at = [&](double x, double y) {
    return Vec3(f.w - qd.zx(x, y) * f.u - qd.zy(x, y) * f.v).normalized();
  };
  if (!dir) {
    double x = 0.0, y = 0.0;
    if (!closest_point(qd, ql.x, ql.y, ql.z, x, y) || std::hypot(x, y) > reach) {
      x = ql.x;  // q's foot straight below it in the frame
      y = ql.y;
      if (std::hypot(x, y) > reach) return mean_projection(q, dir, mean_point);
    }
    return with_residual(lsp_on(q, to_offset(x, y), normal_at(x, y), FittedSurface::quadric));
  }
  // DP: z0 + t ez = quadric(x0 + t ex, y0 + t ey), a quadratic in t (units of the spread).
  const double ex = dir->dot(f.u), ey = dir->dot(f.v), ez = dir->dot(f.w);
  const double a = -(qd.k[3] * ex * ex + qd.k[4] * ex * ey + qd.k[5] * ey * ey);
  const double b = ez - (qd.zx(ql.x, ql.y) * ex + qd.zy(ql.x, ql.y) * ey);
  const double c = ql.z - qd.z(ql.x, ql.y);
  double t = 0.0;
  if (!nearest_root(a, b, c, t) || std::hypot(ql.x + t * ex, ql.y + t * ey) > reach)
    return plane_projection(f, reach, q, dir, mean_point);  // the line misses the fitted patch
  return with_residual(dp_on(q, *dir, t * f.s, FittedSurface::quadric));
}

namespace {

// The normal weights' factors of the set's points into `factors`: the turn of each point's normal
// from q's, the normal of the set's point nearest to q (`nearest`, its index in the set; q's own
// where q is a cloud point, as in thinning). False (none) where the set is empty or has no
// positions, the cloud no normals, or that point no normal.
bool normal_factors(const FitSet& set, const kernels::Nearest& nearest, const FitScales& scales,
                    std::span<double> factors) {
  if (!(scales.bandwidth_degrees > 0.0) || scales.normals.empty() || set.dx.empty() ||
      set.at.size() != set.dx.size())
    return false;
  const PointNormals& n = scales.normals;
  n.ensure(set.at);
  const std::uint32_t k = set.at[nearest.index];
  const double nq[3] = {n.x[k], n.y[k], n.z[k]};
  if (nq[0] == 0.0 && nq[1] == 0.0 && nq[2] == 0.0) return false;
  const double inv_width = 1.0 / (1.0 - std::cos(scales.bandwidth_degrees * std::acos(-1.0) / 180.0));
  kernels::normal_factors(n.x, n.y, n.z, set.at, nq, inv_width, factors.first(set.at.size()));
  return true;
}

// `set` weighed at scale h (0: with the set's own weights), times `factors` (none where empty):
// the weights go into `scaled` where they are not the set's own. d2_min is the set's least squared
// distance from q.
FitSet weighed(const FitSet& set, double h, double d2_min, std::span<const double> factors,
               std::span<double> scaled) {
  FitSet fitted = set;
  const std::size_t n = set.alpha.size();
  if (h > 0.0) {
    kernels::inverse_quartic_weights(set.dx, set.dy, set.dz, kOrigin, kernels::weight_scale(d2_min, h),
                                     scaled.first(n));
    if (!factors.empty())
      for (std::size_t i = 0; i < n; ++i) scaled[i] *= factors[i];
    fitted.alpha = scaled.first(n);
  } else if (!factors.empty()) {
    for (std::size_t i = 0; i < n; ++i) scaled[i] = set.alpha[i] * factors[i];
    fitted.alpha = scaled.first(n);
  }
  return fitted;
}

// The k-th smallest of `d2` (1 <= k <= its size), the (n - k + 1)-th largest (engine/select.hpp),
// from a bracket around a guess: on a surface the count within a distance grows about as its
// square, so the k-th of n lies near k / n of the largest. `scratch` holds as many entries as d2.
double kth_smallest(std::span<const double> d2, std::size_t k, std::span<double> scratch) {
  const std::size_t n = d2.size(), rank = n - k + 1;
  const double largest = *std::max_element(d2.begin(), d2.end());
  const KeyBracket all{0.0, kernels::just_above(largest), n, 0};
  const double guess = largest * static_cast<double>(k) / static_cast<double>(n);
  const double spread = std::min(0.5, 20.0 / static_cast<double>(k));
  return kth_largest(d2, rank, narrowed(d2, rank, all, guess * (1.0 - spread), guess * (1.0 + spread)),
                     scratch);
}

// The squared distances of the set's points from q.
void squared_distances(const FitSet& set, std::span<double> d2) {
  for (std::size_t i = 0; i < set.alpha.size(); ++i)
    d2[i] = set.dx[i] * set.dx[i] + set.dy[i] * set.dy[i] + set.dz[i] * set.dz[i];
}

// The bound below which the k nearest of the squared distances d2 lie, ties included (d2 <= the
// k-th smallest: d2 < the bound). `scratch` holds as many entries as d2.
double nearest_bound(std::span<const double> d2, std::size_t k, std::span<double> scratch) {
  return kernels::just_above(kth_smallest(d2, k, scratch));
}

// The set's points with squared distances d2 below `beyond` (nearest_bound), in the set's order,
// with their entries of `fitted` (the weights the whole set was fitted with) as their weights:
// their columns into `columns` (4 n doubles) and their factors, where there are any, moved to the
// front of `factors`.
FitSet nearest_points(const FitSet& set, std::span<const double> d2, double beyond,
                      std::span<const double> fitted, std::span<double> factors, std::span<double> columns) {
  const std::size_t n = set.alpha.size();
  const std::span<double> x = columns.first(n), y = columns.subspan(n, n), z = columns.subspan(2 * n, n),
                          a = columns.subspan(3 * n, n);
  const kernels::KeptColumn with_factors[] = {
      {set.dx, x}, {set.dy, y}, {set.dz, z}, {fitted.first(n), a}, {factors.first(n), factors}};
  const std::span<const kernels::KeptColumn> kept(with_factors, factors.empty() ? 4 : 5);
  const std::size_t k = kernels::keep_rows_in_range(d2.first(n), -kernels::kUnbounded, beyond, kept);
  return {x.first(k), y.first(k), z.first(k), a.first(k)};
}

// The mean of the factors of the points with squared distances d2 below `beyond`: sums in 8 lanes
// without branches, which the compiler vectorises (a branch on the distance mispredicts half the
// time, and one running sum waits on each add).
double mean_factor_within(std::span<const double> d2, double beyond, std::span<const double> factors) {
  constexpr std::size_t kLanes = 8;
  double sum[kLanes] = {}, count[kLanes] = {};
  const std::size_t n = d2.size(), whole = n - n % kLanes;
  for (std::size_t i = 0; i < whole; i += kLanes)
    for (std::size_t j = 0; j < kLanes; ++j) {
      const double inside = d2[i + j] < beyond ? 1.0 : 0.0;
      sum[j] += inside * factors[i + j];
      count[j] += inside;
    }
  for (std::size_t i = whole; i < n; ++i) {
    const double inside = d2[i] < beyond ? 1.0 : 0.0;
    sum[0] += inside * factors[i];
    count[0] += inside;
  }
  double total = 0.0, inside = 0.0;
  for (std::size_t j = 0; j < kLanes; ++j) {
    total += sum[j];
    inside += count[j];
  }
  return inside > 0.0 ? total / inside : 0.0;
}

// Whether the core's points keep, on average, kFlatCore of their weight under the normal weights
// (`factors`). The core's extent is the one a surface's count of points gives it, a function of
// the set that spares a selection where the whole set's fit is kept.
bool flat_core(std::span<const double> d2, std::size_t core, std::span<const double> factors) {
  const double largest = *std::max_element(d2.begin(), d2.end());
  const double extent = largest * static_cast<double>(core) / static_cast<double>(d2.size());
  return mean_factor_within(d2, extent, factors) >= kFlatCore;
}

}  // namespace

SurfaceProjection project_per_point_scale(const FitSet& set, const Vec3& q, const Vec3* dir,
                                          const Vec3& mean_point, const FitScales& scales,
                                          std::vector<double>& weights) {
  const auto fits_within = [&](const SurfaceProjection& f, double tolerance) {
    return f.surface == FittedSurface::quadric &&
           f.residual <= scales.reference * (1.0 + tolerance * std::sqrt(2.0 / f.n_eff));
  };
  const std::size_t n = set.alpha.size();
  const bool grown = scales.core > 0 && scales.core < n;
  weights.resize((grown ? 7 : 2) * n);  // factors, weights, then the core's distances and columns
  const std::span<double> factors(weights.data(), n), scaled(weights.data() + n, n);
  // The nearest point is in the core too: its distance scales the weights at every h.
  const kernels::Nearest nearest = kernels::nearest_entry(set.dx, set.dy, set.dz, kOrigin);
  const std::span<const double> by_normals = normal_factors(set, nearest, scales, factors)
                                                 ? std::span<const double>(factors)
                                                 : std::span<const double>();
  const double top_h = scales.reweigh ? scales.h : 0.0;
  const FitSet top_set = weighed(set, top_h, nearest.d2, by_normals, scaled);
  FitSet chosen_set = set;
  std::span<const double> chosen_factors = by_normals;
  SurfaceProjection top;
  if (!grown) {
    top = project_onto_quadric(top_set, q, dir, mean_point);
  } else {
    // The set beyond its core is kept only where the surface is a quadric over all of it, and with
    // `whole_where_flat` tried only where the core's points keep most of their weight under the
    // normal weights (the surface is flat about q); elsewhere the choice starts at the core.
    const std::span<double> d2(weights.data() + 2 * n, n), columns(weights.data() + 3 * n, 4 * n);
    const bool test_flat = scales.whole_where_flat && !by_normals.empty();
    if (test_flat) squared_distances(set, d2);
    if (!test_flat || flat_core(d2, scales.core, factors)) {
      top = project_onto_quadric(top_set, q, dir, mean_point);
      if (fits_within(top, kGrownSetTolerance)) return top;
    }
    if (!test_flat) squared_distances(set, d2);  // only where the whole set's fit did not pass
    // The core's fit has the whole set's weights: those at h are scaled by the distance to the
    // nearest point, which is in the core, and the factors are the points' own. The smaller scales
    // weigh the core afresh (its weights are not read then).
    chosen_set = nearest_points(set, d2, nearest_bound(d2, scales.core, columns.first(n)), top_set.alpha,
                                by_normals.empty() ? std::span<double>() : factors, columns);
    if (!by_normals.empty()) chosen_factors = factors.first(chosen_set.alpha.size());
    top = project_onto_quadric(chosen_set, q, dir, mean_point);
  }
  if (scales.count <= 1 || top.surface != FittedSurface::quadric || fits_within(top, kResidualTolerance))
    return top;
  SurfaceProjection chosen = top;
  double h = scales.h;
  for (int j = 1; j < scales.count; ++j) {
    h *= std::sqrt(0.5);
    const SurfaceProjection smaller =
        project_onto_quadric(weighed(chosen_set, h, nearest.d2, chosen_factors, scaled), q, dir, mean_point);
    if (smaller.surface != FittedSurface::quadric) break;  // too few points left for a quadric
    chosen = smaller;
    if (fits_within(smaller, kResidualTolerance)) break;
  }
  return chosen;
}

}  // namespace lsproj
