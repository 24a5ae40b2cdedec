#include "engine/lsp.hpp"

#include "kernels/weights.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <span>
#include <stdexcept>

namespace lsproj {

const char* name_of(StopReason r) {
  switch (r) {
    case StopReason::converged:
      return "converged";
    case StopReason::max_iters:
      return "max_iters";
    case StopReason::min_support:
      return "min_support";
  }
  return "?";
}

double alpha_limit(std::uint32_t K, double alpha_mean, double alpha_max) {
  const double divisor = K < 11 ? 12.0 - K : 2.0;
  return std::min(alpha_mean + (alpha_max - alpha_mean) / divisor, alpha_max);
}

namespace {

Vec3 mean_offset(const kernels::Moments& mom) {
  return Vec3(mom.cx / mom.c0, mom.cy / mom.c0, mom.cz / mom.c0);
}

// The m-th largest of the weights (1 <= m <= alpha.size()), through a copy in `work`.
double mth_largest(std::span<const double> alpha, std::size_t m, std::vector<double>& work) {
  work.assign(alpha.begin(), alpha.end());
  const auto nth = work.begin() + static_cast<std::ptrdiff_t>(m - 1);
  std::nth_element(work.begin(), nth, work.end(), std::greater<>());
  return *nth;
}

}  // namespace

double pass_t(const kernels::Moments& mom, const Vec3* dir) {
  const Vec3 m = mean_offset(mom);
  return dir ? m.dot(*dir) : m.norm();
}

void pass_result(const kernels::Moments& mom, const Vec3& q, const Vec3* dir, Projection& out) {
  const Vec3 m = mean_offset(mom);
  out.t = pass_t(mom, dir);
  if (dir) {
    out.direction = *dir;
    out.point = q + out.t * *dir;
    return;
  }
  out.direction = out.t > 0.0 ? Vec3(m / out.t) : Vec3::Zero();
  out.point = q + m;
}

void fit_result(const EngineParams& prm, const FitSet& set, const Vec3& q, const Vec3* dir,
                const PointNormals& normals, std::vector<double>& weights, Projection& out) {
  if (prm.fit == Fit::mean) return;
  FitScales scales{prm.tuning.fit_residual > 0.0 ? prm.fit_scales : 1, prm.h, prm.tuning.fit_residual};
  scales.core = prm.tuning.fit_core;
  scales.whole_where_flat = prm.tuning.fit_whole_where_flat;
  if (prm.tuning.fit_h > 0.0 && prm.tuning.fit_h != prm.h) {
    scales.h = prm.tuning.fit_h;
    scales.reweigh = true;
  }
  if (prm.tuning.normal_bandwidth > 0.0 && normals.radius == prm.tuning.normal_radius) {
    scales.normals = normals;
    scales.bandwidth_degrees = prm.tuning.normal_bandwidth;
  }
  const SurfaceProjection sp = project_per_point_scale(set, q, dir, out.point, scales, weights);
  if (sp.surface == FittedSurface::mean) return;  // the pass's own p*, n and t stand
  out.point = sp.point;
  out.direction = sp.normal;
  out.t = sp.t;
  out.surface = sp.surface;
  out.residual = sp.residual;
}

namespace {

// The returned set as offsets from q (the fit's input) in the cloud's order. The scheduler runs the
// direct evaluation on the index's points, whose order the fast path's sets keep, so both
// evaluations fit the same numbers in the same order and give the same bits.
FitSet offsets_from(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                    std::span<const double> alpha, const Vec3& q, bool whole_cloud, DirectScratch& s) {
  const std::size_t n = x.size();
  if (whole_cloud) {  // pass 1's set: every point, at its own position
    s.at.resize(n);
    for (std::size_t i = 0; i < n; ++i) s.at[i] = static_cast<std::uint32_t>(i);
  }
  s.dx.resize(n);
  s.dy.resize(n);
  s.dz.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.dx[i] = x[i] - q.x();
    s.dy[i] = y[i] - q.y();
    s.dz[i] = z[i] - q.z();
  }
  return {std::span<const double>(s.dx), std::span<const double>(s.dy), std::span<const double>(s.dz), alpha,
          std::span<const std::uint32_t>(s.at.data(), n)};
}

// Listing 1 of the paper as restated by spec §4. Pass 1 reads the cloud's columns directly; the
// working set S is then gathered into the scratch columns with its weights and shrinks in place.
Projection point_lsp(const CloudView& cloud, const Vec3& q, const Vec3* dir, const EngineParams& prm,
                     DirectScratch& s) {
  const std::size_t n = cloud.size();
  if (n == 0) throw std::invalid_argument("cannot project onto an empty cloud");
  const double qa[3] = {q.x(), q.y(), q.z()};
  const auto scale =
      kernels::weight_scale(kernels::min_squared_distance(cloud.x, cloud.y, cloud.z, qa), prm.h);
  s.alpha.resize(n);
  kernels::inverse_quartic_weights(cloud.x, cloud.y, cloud.z, qa, scale, s.alpha);

  std::span<const double> sx = cloud.x, sy = cloud.y, sz = cloud.z;
  std::span<const double> sa = s.alpha;
  Projection out;
  auto finish = [&](StopReason why) {  // the returned pass: its set S is the one fitted
    out.stop = why;
    if (prm.fit != Fit::mean)
      fit_result(prm, offsets_from(sx, sy, sz, sa, q, sx.data() == cloud.x.data(), s), q, dir, s.normals,
                 s.fit_weights, out);
    return out;
  };
  double t = 0.0;
  for (std::uint32_t K = 1;; ++K) {
    const auto mom = kernels::weighted_moments(sx, sy, sz, sa, qa);
    pass_result(mom, q, dir, out);
    out.iterations = K;
    out.support = sx.size();
    if (s.trace) s.trace->push_back({K, sx.size(), out.t, 0.0, 0});
    if (std::abs(t - out.t) < prm.eps) return finish(StopReason::converged);
    double limit = alpha_limit(K, mom.c0 / static_cast<double>(sx.size()), mom.alpha_max);
    std::size_t kept = kernels::count_at_least(sa, limit);
    if (s.trace) {
      s.trace->back().alpha_limit = limit;
      s.trace->back().kept = kept;
    }
    if (kept < prm.min_support) {
      // Spec §4: pass 1's set is the whole cloud, whose p* is no local projection; it continues
      // as the m heaviest points instead (ties at the m-th weight kept). Later passes stop.
      if (K > 1 || sx.size() < prm.min_support) return finish(StopReason::min_support);
      limit = mth_largest(sa, prm.min_support, s.heaviest);
      kept = kernels::count_at_least(sa, limit);
      if (s.trace) {
        s.trace->back().alpha_limit = limit;
        s.trace->back().kept = kept;
      }
    }
    if (K >= static_cast<std::uint32_t>(prm.max_iters)) return finish(StopReason::max_iters);
    const bool whole_cloud = sx.data() == cloud.x.data();
    if (whole_cloud) {  // first shrink: gather S_2 out of the cloud
      s.x.resize(kept);
      s.y.resize(kept);
      s.z.resize(kept);
    }
    if (whole_cloud) s.at.resize(kept);  // S_2's positions are the cloud's own
    kernels::keep_at_least(sx, sy, sz, sa, whole_cloud ? std::span<const std::uint32_t>() : s.at, limit, s.x,
                           s.y, s.z, s.alpha, s.at);
    s.at.resize(kept);
    sx = std::span<const double>(s.x.data(), kept);
    sy = std::span<const double>(s.y.data(), kept);
    sz = std::span<const double>(s.z.data(), kept);
    sa = std::span<const double>(s.alpha.data(), kept);
    t = out.t;
  }
}

}  // namespace

Projection project_lsp_direct(const CloudView& cloud, const Vec3& q, const EngineParams& params,
                              DirectScratch& scratch) {
  return point_lsp(cloud, q, nullptr, params, scratch);
}

Projection project_dp_direct(const CloudView& cloud, const Vec3& q, const Vec3& direction,
                             const EngineParams& params, DirectScratch& scratch) {
  const double len = direction.norm();
  if (!(std::isfinite(len) && len > 0.0))
    throw std::invalid_argument("projection direction must be finite and non-zero");
  const Vec3 unit = direction / len;
  return point_lsp(cloud, q, &unit, params, scratch);
}

}  // namespace lsproj
