#include "ops/surface/fit_surface.hpp"

#include "core/bspline_basis.hpp"
#include "engine/kdtree.hpp"
#include "engine/scheduler.hpp"
#include "ops/curve.hpp"
#include "ops/surface/boundary.hpp"
#include "ops/surface/closest.hpp"
#include "ops/surface/least_squares.hpp"

#include <lsproj/errors.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>

namespace lsproj {

namespace {

// The DBS: a bicubic net of 12 spans along the longer side (it only has to carry the
// parameterization), faired as the final surface is.
constexpr std::size_t kBaseSpans = 12;
constexpr std::size_t kBaseSamples = 25;  // the DBS grid's fewest points per direction (6 per span)
// The nets the cross-validation tries (spans along the longer side); at least 20 points per control.
constexpr std::size_t kTrialSpans[] = {4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128};
constexpr std::size_t kPointsPerControl = 20;
// A parameter correction is kept going while it cuts the sum of squared distances by 0.1 %.
constexpr double kCorrectionGain = 1e-3;

// Spans along u and v for `longer` spans along the longer side; ratio = v's length over u's.
std::pair<std::size_t, std::size_t> spans_for(std::size_t longer, double ratio) {
  const auto other = [&](double r) {
    return std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(static_cast<double>(longer) * r)));
  };
  return ratio <= 1 ? std::pair{longer, other(ratio)} : std::pair{other(1 / ratio), longer};
}

SurfaceSamples parameter_grid(std::size_t nu, std::size_t nv) {
  SurfaceSamples g;
  for (std::size_t i = 0; i < nu; ++i)
    for (std::size_t j = 0; j < nv; ++j) {
      g.u.push_back(static_cast<double>(i) / static_cast<double>(nu - 1));
      g.v.push_back(static_cast<double>(j) / static_cast<double>(nv - 1));
    }
  g.x.resize(g.u.size(), Vec3::Zero());
  return g;
}

std::vector<Vec3> evaluate(const BSplineSurface& s, const SurfaceSamples& g) {
  std::vector<Vec3> out(g.size());
  for (std::size_t k = 0; k < g.size(); ++k) out[k] = s.at(g.u[k], g.v[k]);
  return out;
}

void check_near_cloud(const PatchBoundary& b, const CloudView& cloud, const EngineParams& params,
                      const RunOptions& run, const SpatialIndex* index) {
  const auto samples = sample_polyline(b.polyline, 64, true);
  const auto projected = project_points(cloud, samples, params, run, index);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double d = (projected[i] - samples[i]).norm();
    if (!(d <= 5 * params.h))
      throw std::invalid_argument("the boundary lies " + std::to_string(d) + " from the cloud near (" +
                                  std::to_string(samples[i].x()) + ", " + std::to_string(samples[i].y()) +
                                  ", " + std::to_string(samples[i].z()) +
                                  "), more than 5 h = " + std::to_string(5 * params.h));
  }
}

// The squared distance to the nearest cloud point: through the spatial index where there is one,
// else a k-d tree built for the purpose.
class NearestPoint {
 public:
  NearestPoint(const CloudView& cloud, const SpatialIndex* index) : index_(index) {
    if (!index_) tree_.emplace(cloud);
  }
  double squared_distance(const Vec3& p) const {
    const double q[3] = {p.x(), p.y(), p.z()};
    if (index_) return index_->nearest_squared_distance(q);
    std::size_t i = 0;
    double d2 = 0;
    tree_->tree.knnSearch(q, 1, &i, &d2);
    return d2;
  }

 private:
  const SpatialIndex* index_;
  std::optional<CloudTree> tree_;
};

// The DBS rounds: each grid point moves along the DBS normal by the normal part of its LSP
// displacement (the tangential part, the working set's mean drifting along the cloud and inwards
// at its edges, would pull the patch's sides in), and a new DBS is fitted to the moved grid. The
// fairing is light: its pull along the surface adds up round after round (at 1e-2 the ends of a
// twisted strip slid by 5 sigma, at 1e-3 by 3; docs/notes/2026-12-25-surface-fitting.md).
BSplineSurface dynamic_base_surface(const PatchBoundary& b, const CloudView& cloud,
                                    const EngineParams& params, const SurfaceOptions& o,
                                    const RunOptions& run, const SpatialIndex* index, double ratio,
                                    SurfaceFitReport& report) {
  const auto [su, sv] = spans_for(kBaseSpans, ratio);
  BSplineSurface dbs = clamped_surface(3, 3, su + 3, sv + 3);
  SurfaceSamples grid = parameter_grid(std::max<std::size_t>(kBaseSamples, 6 * su + 1),
                                       std::max<std::size_t>(kBaseSamples, 6 * sv + 1));
  for (std::size_t k = 0; k < grid.size(); ++k) grid.x[k] = coons_point(b, grid.u[k], grid.v[k]);
  fit_controls(dbs, grid, o.smoothing, run);
  const double tolerance = o.base_tolerance > 0 ? o.base_tolerance : params.h / 100;
  const NearestPoint nearest(cloud, index);
  std::vector<Vec3> at = evaluate(dbs, grid);
  for (int round = 0; round < o.base_iterations; ++round) {
    if (run.cancelled()) throw Cancelled();
    const auto projected = project_points(cloud, at, params, run, index);
    // The moved grid, less the points with no cloud point within h of where they moved: those lie
    // over a hole (the LSP projection pulls them towards its rim) and are left to the fairing.
    SurfaceSamples moved_grid = grid;
    for (std::size_t k = 0; k < grid.size(); ++k) {
      const SurfaceJet j = surface_jet(dbs, grid.u[k], grid.v[k], 1);
      const Vec3 n = j.su.cross(j.sv);
      moved_grid.x[k] =
          n.norm() > 0 ? Vec3(at[k] + (projected[k] - at[k]).dot(n) / n.squaredNorm() * n) : projected[k];
    }
    std::vector<std::size_t> kept;
    for (std::size_t k = 0; k < grid.size(); ++k)
      if (nearest.squared_distance(moved_grid.x[k]) <= params.h * params.h) kept.push_back(k);
    // Too few supported points for the net (a first Coons patch far from the cloud): all of them.
    if (kept.size() < 4 * dbs.control.size()) {
      kept.resize(grid.size());
      std::iota(kept.begin(), kept.end(), std::size_t{0});
    } else {
      SurfaceSamples supported;
      for (const std::size_t k : kept) {
        supported.u.push_back(grid.u[k]);
        supported.v.push_back(grid.v[k]);
        supported.x.push_back(moved_grid.x[k]);
      }
      moved_grid = std::move(supported);
    }
    fit_controls(dbs, moved_grid, o.smoothing, run);
    // Settled once no supported grid point moves further across the DBS: the fairing also lets the
    // grid slide slowly along it, which changes the parameterization, not the surface.
    const std::vector<Vec3> next = evaluate(dbs, grid);
    double moved = 0;
    for (const std::size_t k : kept) {
      const SurfaceJet j = surface_jet(dbs, grid.u[k], grid.v[k], 1);
      const Vec3 n = j.su.cross(j.sv);
      const Vec3 d = next[k] - at[k];
      moved = std::max(moved, n.norm() > 0 ? std::abs(d.dot(n)) / n.norm() : d.norm());
    }
    at = next;
    report.base_moves.push_back(moved);
    report.iterations = round + 1;
    if (moved < tolerance) {
      report.converged = true;
      break;
    }
  }
  return dbs;
}

enum class Fate : unsigned char { used, outside, far };

// Every cloud point's foot on the DBS; those inside its domain and within max_distance are the data.
SurfaceSamples parameterize(const CloudView& cloud, const BSplineSurface& dbs, double max_distance,
                            const RunOptions& run, std::vector<std::size_t>& used, SurfaceFitReport& report) {
  const std::size_t su = dbs.count_u - 3, sv = dbs.count_v - 3;
  const SurfaceSeeds seeds(dbs, 8 * su + 1, 8 * sv + 1);
  std::vector<Fate> fate(cloud.size());
  std::vector<double> u(cloud.size()), v(cloud.size());
  for_each_block(cloud.size(), run, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 x = cloud.point(i);
      double u0, v0, d0;
      seeds.nearest(x, u0, v0, d0);
      if (d0 - seeds.cell_radius() > max_distance) {
        fate[i] = Fate::far;
        continue;
      }
      const SurfaceFoot f = closest_point(dbs, x, u0, v0);
      fate[i] = !f.inside ? Fate::outside : std::abs(f.distance) > max_distance ? Fate::far : Fate::used;
      u[i] = f.u;
      v[i] = f.v;
    }
  });
  SurfaceSamples data;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    report.points_outside += fate[i] == Fate::outside;
    report.points_far += fate[i] == Fate::far;
    if (fate[i] != Fate::used) continue;
    used.push_back(i);
    data.u.push_back(u[i]);
    data.v.push_back(v[i]);
    data.x.push_back(cloud.point(i));
  }
  return data;
}

// Each sample's parameters moved to its foot on s (Newton from where they are); returns the sum of
// squared distances and fills the signed distances.
double correct_parameters(const BSplineSurface& s, SurfaceSamples& data, std::vector<double>& distance,
                          const RunOptions& run) {
  distance.resize(data.size());
  for_each_block(data.size(), run, [&](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      const SurfaceFoot f = closest_point(s, data.x[k], data.u[k], data.v[k], false);
      data.u[k] = f.u;
      data.v[k] = f.v;
      distance[k] = f.distance;
    }
  });
  double rss = 0;
  for (const double d : distance) rss += d * d;
  return rss;
}

// A surface fitted on the given parameters, then the parameters corrected onto it: the chosen net's
// first fit, and each parameter correction.
struct Fitted {
  BSplineSurface surface;
  SurfaceSamples data;  // with the corrected parameters
  std::vector<double> distance;
  double rss = 0;
};

Fitted correct(BSplineSurface s, SurfaceSamples data, const RunOptions& run) {
  Fitted f{std::move(s), std::move(data), {}, 0};
  f.rss = correct_parameters(f.surface, f.data, f.distance, run);
  return f;
}

// Sum of |s(u_k, v_k) - x_k|^2 at the samples' own parameters (fixed blocks, summed in order).
double residual_rss(const BSplineSurface& s, const SurfaceSamples& data, const RunOptions& run) {
  RunOptions blocks = run;
  blocks.block_size = 4096;
  std::vector<double> partial((data.size() + blocks.block_size - 1) / blocks.block_size, 0.0);
  for_each_block(data.size(), blocks, [&](std::size_t begin, std::size_t end) {
    double sum = 0;
    for (std::size_t k = begin; k < end; ++k) sum += (s.at(data.u[k], data.v[k]) - data.x[k]).squaredNorm();
    partial[begin / blocks.block_size] = sum;
  });
  double rss = 0;
  for (const double x : partial) rss += x;
  return rss;
}

// The net by generalized cross-validation over growing nets, each fitted on the DBS parameters:
// GCV = N RSS / (N - m)^2 with RSS the residuals at those parameters, where the fit is linear and
// GCV estimates the prediction error (the distances after parameter correction are not: a net that
// wiggles or folds round the points shortens them). Stops after two nets that do not improve on
// the best, and at the first that folds over. Returns the best net's surface.
BSplineSurface choose_net(const SurfaceSamples& data, const SurfaceOptions& o, double ratio,
                          const RunOptions& run, SurfaceFitReport& report) {
  const auto p = static_cast<std::size_t>(o.degree);
  const double n = static_cast<double>(data.size());
  BSplineSurface best;
  double best_gcv = std::numeric_limits<double>::infinity();
  int worse = 0;
  for (const std::size_t spans : kTrialSpans) {
    const auto [su, sv] = spans_for(spans, ratio);
    const std::size_t cu = su + p, cv = sv + p, m = cu * cv;
    if (m * kPointsPerControl > data.size() && !best.control.empty()) break;
    if (run.cancelled()) throw Cancelled();
    BSplineSurface trial = clamped_surface(o.degree, o.degree, cu, cv);
    fit_controls(trial, data, o.smoothing, run);
    const double rss = residual_rss(trial, data, run);
    const double gcv = n * rss / ((n - static_cast<double>(m)) * (n - static_cast<double>(m)));
    const std::size_t folds = count_fold_overs(trial, run);
    report.trials.push_back({cu, cv, std::sqrt(rss / n), gcv, folds});
    if (folds && !best.control.empty()) break;
    if (gcv < best_gcv || best.control.empty()) {
      best_gcv = gcv;
      best = std::move(trial);
      worse = 0;
    } else if (++worse == 2) {
      break;
    }
  }
  return best;
}

}  // namespace

void check_surface_options(const SurfaceOptions& o) {
  if (o.degree < 1 || o.degree > kMaxSurfaceDegree)
    throw std::invalid_argument("the degree must be 1.." + std::to_string(kMaxSurfaceDegree));
  const auto p = static_cast<std::size_t>(o.degree);
  if ((o.control_u == 0) != (o.control_v == 0))
    throw std::invalid_argument("give both control counts (U,V) or neither");
  if (o.control_u && (o.control_u <= p || o.control_v <= p || o.control_u > 4096 || o.control_v > 4096))
    throw std::invalid_argument("the control counts must be in [degree + 1, 4096]");
  if (!(o.smoothing >= 0) || !std::isfinite(o.smoothing))
    throw std::invalid_argument("the smoothing must be >= 0");
  if (!(o.max_distance >= 0) || !std::isfinite(o.max_distance))
    throw std::invalid_argument("the maximum distance must be >= 0");
  if (o.corrections < 0 || o.corrections > 100) throw std::invalid_argument("the corrections must be 0..100");
  if (o.base_iterations < 1 || o.base_iterations > 1000)
    throw std::invalid_argument("the base iterations must be 1..1000");
  if (!(o.base_tolerance >= 0) || !std::isfinite(o.base_tolerance))
    throw std::invalid_argument("the base tolerance must be >= 0");
}

SurfaceResult fit_surface_on(const CloudView& cloud, const std::vector<Vec3>& boundary,
                             const EngineParams& params, const SurfaceOptions& o, const RunOptions& run,
                             const SpatialIndex* index) {
  check_surface_options(o);
  const PatchBoundary b = patch_boundary(boundary, o.corners);
  check_near_cloud(b, cloud, params, run, index);
  const double ratio = (b.lengths[1] + b.lengths[3]) / std::max(b.lengths[0] + b.lengths[2], 1e-300);
  SurfaceResult r;
  r.corners = b.corners;
  auto clock = std::chrono::steady_clock::now();
  const auto phase = [&](const char* name) {
    const auto now = std::chrono::steady_clock::now();
    r.report.seconds.emplace_back(name, std::chrono::duration<double>(now - clock).count());
    clock = now;
  };
  r.base = dynamic_base_surface(b, cloud, params, o, run, index, ratio, r.report);
  phase("base");
  const double max_distance = o.max_distance > 0 ? o.max_distance : 3 * params.h;
  SurfaceSamples data = parameterize(cloud, r.base, max_distance, run, r.used, r.report);
  phase("parameterize");
  const auto p = static_cast<std::size_t>(o.degree);
  const std::size_t fewest = std::max<std::size_t>(16, kPointsPerControl * (p + 2) * (p + 2));
  if (data.size() < fewest)
    throw std::invalid_argument(
        "only " + std::to_string(data.size()) + " cloud points lie inside the boundary within " +
        std::to_string(max_distance) + " of the base surface: too few to fit a surface (at least " +
        std::to_string(fewest) + ")");
  BSplineSurface chosen;
  if (o.control_u) {
    chosen = clamped_surface(o.degree, o.degree, o.control_u, o.control_v);
    fit_controls(chosen, data, o.smoothing, run);
  } else {
    chosen = choose_net(data, o, ratio, run, r.report);
  }
  Fitted fit = correct(std::move(chosen), std::move(data), run);
  phase("select");
  // Parameter corrections while they pay: each refit on the corrected parameters must cut the RSS
  // by kCorrectionGain, else the better of the two is kept and the corrections stop.
  for (int c = 0; c < o.corrections; ++c) {
    if (run.cancelled()) throw Cancelled();
    BSplineSurface refit = fit.surface;
    fit_controls(refit, fit.data, o.smoothing, run);
    Fitted next = correct(std::move(refit), fit.data, run);
    r.report.corrections = c + 1;
    const bool pays = next.rss < (1 - kCorrectionGain) * fit.rss;
    if (next.rss < fit.rss) fit = std::move(next);
    if (!pays) break;
  }
  r.surface = std::move(fit.surface);
  r.distance = std::move(fit.distance);
  data = std::move(fit.data);
  const double rss = fit.rss;
  r.u = std::move(data.u);
  r.v = std::move(data.v);
  r.report.points_used = r.used.size();
  r.report.rms = std::sqrt(rss / static_cast<double>(r.used.size()));
  for (const double d : r.distance) r.report.max = std::max(r.report.max, std::abs(d));
  r.report.fold_overs = count_fold_overs(r.surface, run);
  phase("fit");
  return r;
}

}  // namespace lsproj
