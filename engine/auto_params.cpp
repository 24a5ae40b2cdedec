#include "engine/auto_params.hpp"

#include "engine/fast_path/fast_lsp.hpp"
#include "engine/spacing.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace lsproj {

namespace {

constexpr std::size_t kSample = 2048;      // points whose self-projection measures the noise
constexpr std::size_t kFirstSupport = 64;  // the support of the first noise estimate
constexpr std::size_t kMinSupport = 32, kMaxSupport = 512;
constexpr double kSupportScale = 36.0;      // m = kSupportScale (1 + noise / spacing)^3 ...
constexpr double kLowNoiseSupport = 200.0;  // ... + kLowNoiseSupport x (1 - x)^2 below 1 spacing
constexpr double kRadiusToScale = 0.7;      // h over the distance to the m-th nearest point
constexpr int kRounds = 3;                  // noise estimates, each followed by a choice of support
// Past the largest support, h = kRadiusToScale x the radius x (1 + kWidening (x - kWidenFrom)) for
// an estimate of x spacings, at most kMaxWidening.
constexpr double kWidenFrom = 2.1, kWidening = 0.68, kMaxWidening = 2.0;
// The normal weights, for x spacings of noise up to kNormalWeightsUpTo: normals within
// kNormalRadius + kNormalRadiusPerSpacing x spacings, the bandwidth kNormalBandwidthPerSpacing x
// degrees between kMinNormalBandwidth and kMaxNormalBandwidth, and the fit's h widened by up to
// kNormalFitWidening, from kWidenFitFrom to kWidenFitFrom + kWidenFitOver spacings (docs/fit.md,
// "Normal weights").
constexpr double kNormalRadius = 3.0, kNormalRadiusPerSpacing = 3.0;
constexpr double kMinNormalBandwidth = 10.0, kNormalBandwidthPerSpacing = 30.0, kMaxNormalBandwidth = 22.5;
constexpr double kNormalFitWidening = 0.25, kWidenFitFrom = 0.25, kWidenFitOver = 0.25;
constexpr double kNormalWeightsUpTo = 1.25;
// With them, a grown S_K and its core are kFlatSet x larger within kFlatSetFull spacings of
// kFlatSetPeak (the factor falling to 1 at kFlatSetNone from it), S_K fitted whole only where the
// core's normals agree with q's (docs/fit.md, "A larger set where the normals agree").
constexpr double kFlatSet = 1.5, kFlatSetPeak = 0.5, kFlatSetFull = 0.1, kFlatSetNone = 0.2;
// With the automatic support and h, S_K is the kHeaviestSet x m heaviest (nearest) points for the
// rule's m, which the LSP's h keeps at pass 1 (its ball of alpha_max / 11 holds fewer): the fit
// weighs them with the h the rule chose, and pass 1 needs no far field (docs/fit.md, "The m
// nearest"). At the largest m, S_K is kLargestSet x m times the fit's widening, and the per-point
// scale's reference is measured on the kLargestReferenceSet x m nearest.
constexpr double kHeaviestSet = 1.55, kLargestSet = 1.1, kLargestReferenceSet = 1.3, kLspScale = 0.4;
// Below the largest m, S_K is 1 + kLowNoiseSet times larger at kLowNoisePeak spacings of noise (the
// factor falling to 1 at none and at twice that), with the reference on the kHeaviestSet x m nearest.
constexpr double kLowNoiseSet = 0.5, kLowNoisePeak = 0.25;
// Below the largest m, S_K is kGrownSet x that set, and the per-point scale falls back to its
// kCoreSet x nearest where the fit of all of S_K has residuals the noise does not explain
// (docs/fit.md, "A grown set and its core").
constexpr double kGrownSet = 1.5, kCoreSet = 0.8;
// Sample queries between dropped pages of an out-of-core index: each query reads the pages of the
// leaves around it, which would otherwise stay resident for the whole sample.
constexpr std::size_t kReleaseEvery = 64;
// The sample's queries per task where it runs in parallel (a few tasks per thread).
constexpr std::size_t kSampleBlock = 16;
// The smallest set whose residuals measure the noise's level (the quadric needs 24 effective points),
// and the fall of the median residual variance, set over half of it, that shows misfit: chosen on the
// fit set (bull, camel, fandisk at 2e4 and 2e5 points), where a halving without misfit lowered it by
// 2-13 % (the smaller ball cuts off more of the noise) and with misfit by 16-45 %.
constexpr std::size_t kLeastReferenceSet = 64;
constexpr double kMisfitDrop = 0.85;
// How many of the noise's deviations a set's ball must reach for its residuals to measure the noise:
// 3 of the true one, which the displacements' estimate reads about 25 % low at 4 spacings (docs/fit.md).
constexpr double kNoiseDeviations = 4.0;

// The rule's supports and set sizes, rounded to a multiple of 16.
std::size_t round_to_16(double n) {
  return static_cast<std::size_t>(16.0 * std::round(n / 16.0));
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Drops the mapped pages of an out-of-core index and cloud (no-ops in memory).
struct PageRelease {
  const SpatialIndex& index;
  const std::function<void()>& cloud;
  void operator()() const {
    index.release_pages();
    if (cloud) cloud();
  }
  // Whether nothing is mapped (releasing is then a no-op).
  bool in_memory() const { return !index.out_of_core() && !cloud; }
};

// Every (n / kSample)-th point of the cloud, in its order.
Cloud strided_sample(const CloudView& cloud, const PageRelease& release) {
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / kSample);
  Cloud s;
  for (std::size_t i = 0; i < cloud.size(); i += stride) {
    s.push_point(cloud.x[i], cloud.y[i], cloud.z[i]);
    if (s.size() % kReleaseEvery == 0) release();
  }
  return s;
}

// The sample's queries are run in parts, each in parallel, the pages dropped after each: all of
// them at once where nothing is mapped.
std::size_t sample_part(const Cloud& sample, const PageRelease& release) {
  return release.in_memory() ? std::max<std::size_t>(1, sample.size()) : kReleaseEvery;
}

// Median over the sample of the distance to the m-th nearest point (0 where m is too large).
double support_radius(const SpatialIndex& index, const Cloud& sample, std::size_t m, double spacing,
                      const RunOptions& run, const PageRelease& release) {
  RunOptions blocks = run;
  blocks.block_size = kSampleBlock;
  std::vector<double> r(sample.size());
  const std::size_t part = sample_part(sample, release);
  for (std::size_t first = 0; first < sample.size(); first += part) {
    for_each_block(std::min(part, sample.size() - first), blocks, [&](std::size_t begin, std::size_t end) {
      FastScratch scratch;
      for (std::size_t i = first + begin; i < first + end; ++i) {
        const double q[3] = {sample.x[i], sample.y[i], sample.z[i]};
        r[i] = mth_nearest_distance(index, q, m, spacing, scratch);
      }
    });
    release();  // once the part's queries are done
  }
  return median(std::move(r));
}

// The sample projected with `prm` by the fast path, the pages dropped every kReleaseEvery queries.
std::vector<Projection> project_sample(const CloudView& cloud, const SpatialIndex& index, const Cloud& sample,
                                       const EngineParams& prm, const RunOptions& run,
                                       const PageRelease& release) {
  RunOptions quiet = run;
  quiet.progress = nullptr;
  quiet.exact = false;
  quiet.block_size = kSampleBlock;
  const std::size_t part = sample_part(sample, release);
  std::vector<Projection> out;
  out.reserve(sample.size());
  for (std::size_t first = 0; first < sample.size(); first += part) {
    const std::size_t n = std::min(part, sample.size() - first);
    const CloudView part{sample.view().x.subspan(first, n), sample.view().y.subspan(first, n),
                         sample.view().z.subspan(first, n)};
    const auto r = project_queries(cloud, part, prm, std::nullopt, quiet, &index);
    out.insert(out.end(), r.begin(), r.end());
    release();
  }
  return out;
}

// The noise's standard deviation from the sample's displacements under thinning with `prm`
// (the median absolute displacement, scaled to a Gaussian's sigma: robust to edges and outliers).
double noise_estimate(const CloudView& cloud, const SpatialIndex& index, const Cloud& sample,
                      const EngineParams& prm, const RunOptions& run, const PageRelease& release) {
  std::vector<double> t;
  for (const auto& r : project_sample(cloud, index, sample, prm, run, release)) t.push_back(std::abs(r.t));
  return 1.4826 * median(std::move(t));
}

// The median over the sample of the quadric's residual variance with `prm` at its one scale: the
// level of a point's residuals where the surface is smooth at h, which most of a scan is.
double residual_reference(const CloudView& cloud, const SpatialIndex& index, const Cloud& sample,
                          EngineParams prm, const RunOptions& run, const PageRelease& release) {
  prm.fit_scales = 1;
  std::vector<double> v;
  for (const auto& r : project_sample(cloud, index, sample, prm, run, release))
    if (r.surface == FittedSurface::quadric) v.push_back(r.residual);
  return median(std::move(v));
}

// The noise's level for the per-point choice of scale: the sample's median residual variance on the
// reference set, or on a half of it, a quarter, ... while each halving shows misfit. Where the surface
// is not a quadric over a set, its misfit adds to the residuals and falls about 8-fold when the set
// halves (the cubic terms' share goes as the radius to the 6th); the noise's own share falls only a
// little (the smaller ball cuts more of it off). So a set is halved while its median falls below
// kMisfitDrop of the larger set's and the smaller ball still reaches kNoiseDeviations deviations of
// the noise (its own, and the displacements' estimate), down to kLeastReferenceSet points.
double noise_reference(const CloudView& cloud, const SpatialIndex& index, const Cloud& sample,
                       EngineParams at, double spacing, const RunOptions& run, const PageRelease& release) {
  double level = residual_reference(cloud, index, sample, at, run, release);
  for (std::size_t smaller = at.min_support / 2; smaller >= kLeastReferenceSet && level > 0.0; smaller /= 2) {
    at.min_support = round_to_16(static_cast<double>(smaller));
    const double v = residual_reference(cloud, index, sample, at, run, release);
    if (!(v > 0.0 && v < kMisfitDrop * level)) break;
    // The ball's radius only where the halving shows misfit: on most scans the first one does not.
    const double radius =
        support_radius(index, sample, at.min_support, spacing > 0.0 ? spacing : at.h, run, release);
    if (radius < kNoiseDeviations * std::max(std::sqrt(v), at.noise)) break;
    level = v;
  }
  return level;
}

}  // namespace

std::size_t support_for_noise(double noise_spacings) {
  const double x = std::isfinite(noise_spacings) ? std::max(noise_spacings, 0.0) : 0.0;
  // Fitted to the best fixed supports of the thinning benchmark (docs/fit.md): 64 at 0.25 spacings
  // of noise, 256 at 1, on a 1M-point camel; with the per-point scale, which shrinks the fit where a
  // large support crosses an edge, 96 and 144 at 0.25 and 0.5 spacings did better on five of six
  // shapes, hence the second term, which is gone by 1 spacing and 0 for a clean scan.
  const double low_noise = x < 1.0 ? kLowNoiseSupport * x * (1.0 - x) * (1.0 - x) : 0.0;
  const double m = kSupportScale * (1.0 + x) * (1.0 + x) * (1.0 + x) + low_noise;
  return std::clamp(round_to_16(std::min(m, static_cast<double>(kMaxSupport))), kMinSupport, kMaxSupport);
}

double scale_widening_for_noise(double noise_spacings) {
  // Fitted on the pig mesh at 1M points (docs/fit.md): the estimate reads 1.84 spacings at 2 of true
  // noise, where widening gained 3 % at twice the time, and 2.98 at 4, where h x 1.6 gave 41 % less
  // error than x 1 (x 2: 38 %).
  const double x = std::isfinite(noise_spacings) ? noise_spacings : 0.0;
  return std::clamp(1.0 + kWidening * (x - kWidenFrom), 1.0, kMaxWidening);
}

double set_growth_for_noise(double noise_spacings) {
  // About 0.25 spacings a set 1.5 x the reference's did better on all six benchmark meshes; a clean
  // scan wants small sets, and at 0.5 and 1 spacing the meshes disagree (docs/fit.md).
  const double x = std::isfinite(noise_spacings) ? noise_spacings : 0.0;
  return 1.0 + kLowNoiseSet * std::max(0.0, 1.0 - std::abs(x - kLowNoisePeak) / kLowNoisePeak);
}

NormalWeightsRule normal_weights_for_noise(double noise_spacings) {
  // From the thinning benchmark (docs/fit.md, "Normal weights" and "Where the linear fits stop"):
  // a radius that grows with the noise averages the normals' noise down; a narrow bandwidth keeps
  // a crease's other side out of the fit, which lets a flatter kernel average more of the set's own
  // side (at 0.375 to 1 spacing all six benchmark meshes gained; at 0.25, where the bandwidth is
  // already at its floor, the wider kernel helped three and cost three). At 2 spacings the weights
  // cost every mesh tried.
  const double x = noise_spacings;
  if (!(x >= 0.0 && x <= kNormalWeightsUpTo)) return {};
  return {kNormalRadius + kNormalRadiusPerSpacing * x,
          std::clamp(kNormalBandwidthPerSpacing * x, kMinNormalBandwidth, kMaxNormalBandwidth),
          1.0 + kNormalFitWidening * std::clamp((x - kWidenFitFrom) / kWidenFitOver, 0.0, 1.0),
          1.0 + (kFlatSet - 1.0) *
                    std::clamp((kFlatSetNone - std::abs(x - kFlatSetPeak)) / (kFlatSetNone - kFlatSetFull),
                               0.0, 1.0)};
}

namespace {

// The support and h from the noise (docs/fit.md): each round estimates the noise with the support
// the previous one chose; the last choice is applied without a further estimate.
// `auto_support` and `auto_scale`: whether the user left m, and h, to the rule.
// Returns the last noise estimate in spacings, the spacing (0 where the support was given), and
// the min-support the residual reference is measured with (0: the chosen one).
struct NoiseInSpacings {
  double noise = 0.0, spacing = 0.0;
  std::size_t reference_support = 0;
};
NoiseInSpacings choose_support(const Params& params, bool auto_support, bool auto_scale,
                               const CloudView& cloud, const SpatialIndex& index, const Cloud& sample,
                               double spacing, const RunOptions& run, const PageRelease& release,
                               EngineParams& r) {
  const auto choose = [&](std::size_t support, double radius) {
    r.min_support = support;
    if (auto_scale) r.h = kRadiusToScale * radius;
    r.eps = params.eps ? *params.eps : params.eps_factor * r.h;
  };
  std::size_t m = params.min_support.value_or(kFirstSupport);
  double radius = support_radius(index, sample, m, spacing, run, release);
  double noise_spacings = 0.0;  // the last estimate, in the spacings of the support it used
  double area_spacing = 0.0;
  for (int round = 0; radius > 0.0; ++round) {
    choose(m, radius);
    if (!auto_support || round == kRounds) break;
    r.noise = noise_estimate(cloud, index, sample, r, run, release);
    // The mean spacing (sqrt(area / N)) from the m-ball: pi r^2 holds m points.
    area_spacing = radius * std::sqrt(std::acos(-1.0) / static_cast<double>(m));
    noise_spacings = r.noise / area_spacing;
    const std::size_t next = support_for_noise(noise_spacings);
    if (next == m) break;
    m = next;
    radius = support_radius(index, sample, m, spacing, run, release);
  }
  // The fit weighs with the chosen h, and past the largest support with a wider one, once, after
  // the estimates (each made with an unwidened h, so the widening does not feed back into them).
  if (auto_support && auto_scale) {
    const double widening = m == kMaxSupport ? scale_widening_for_noise(noise_spacings) : 1.0;
    r.tuning.fit_h = r.h * widening;
    r.h *= kLspScale;
    r.eps = params.eps ? *params.eps : params.eps_factor * r.h;
    if (m < kMaxSupport) {
      const double set = kHeaviestSet * static_cast<double>(m),
                   grown = set * set_growth_for_noise(noise_spacings);
      r.min_support = round_to_16(kGrownSet * grown);
      r.tuning.fit_core = round_to_16(kCoreSet * grown);
      return {noise_spacings, area_spacing, round_to_16(set)};
    }
    // The set grows with the fit's h; the reference stays that of a fixed set, the noise's level
    // without the wider set's bias, which the per-point scale is to catch.
    r.min_support = round_to_16(kLargestSet * static_cast<double>(m) * widening);
    return {noise_spacings, area_spacing, round_to_16(kLargestReferenceSet * static_cast<double>(m))};
  }
  return {noise_spacings, area_spacing};
}

// The fit's h widens with them where it is the rule's (choose_support sets it only then), and a grown
// S_K grows again where they can tell a flat neighbourhood from a turning one.
void choose_normal_weights(const NoiseInSpacings& n, EngineParams& r) {
  const NormalWeightsRule rule = normal_weights_for_noise(n.noise);
  if (!(n.spacing > 0.0) || !(rule.bandwidth_degrees > 0.0)) return;
  r.tuning.normal_radius = rule.radius_spacings * n.spacing;
  r.tuning.normal_bandwidth = rule.bandwidth_degrees;
  if (r.tuning.fit_h > 0.0) r.tuning.fit_h *= rule.fit_widening;
  if (r.tuning.fit_core > 0 && rule.flat_set > 1.0) {
    r.tuning.fit_whole_where_flat = true;
    r.min_support = round_to_16(rule.flat_set * static_cast<double>(r.min_support));
    r.tuning.fit_core = round_to_16(rule.flat_set * static_cast<double>(r.tuning.fit_core));
  }
}

}  // namespace

EngineParams resolve(const Params& params, const CloudView& cloud, const SpatialIndex& index,
                     const RunOptions& run, const std::function<void()>& release_cloud) {
  const PageRelease release{index, release_cloud};
  const double spacing = params.scale ? 0.0 : estimate_spacing(cloud, index, 4096, release_cloud);
  EngineParams r = resolve(params, spacing);
  if (params.fit == Fit::mean) return r;  // the fixed defaults the mean was tuned with (docs/perf-log.md)
  const bool auto_support = !params.min_support;
  const bool auto_scale = !params.scale && !params.scale_factor;
  const bool by_noise = (auto_support || auto_scale) && spacing > 0.0 && cloud.size() >= 4 * kMaxSupport;
  const int scales = params.fit_scales.value_or(kAutoFitScales);
  if (!by_noise && scales <= 1) return r;  // nothing to measure on a sample
  const Cloud sample = strided_sample(cloud, release);
  NoiseInSpacings noise;
  if (by_noise) {
    noise = choose_support(params, auto_support, auto_scale, cloud, index, sample, spacing, run, release, r);
    if (params.normal_weights && auto_support) choose_normal_weights(noise, r);
  }
  if (scales > 1) {
    EngineParams at = r;
    if (noise.reference_support > 0) at.min_support = noise.reference_support;
    at.tuning.fit_core = 0;  // the noise's level on one set
    at.tuning.fit_whole_where_flat = false;
    r.tuning.fit_residual = noise_reference(cloud, index, sample, at, spacing, run, release);
  }
  // Without a reference (no quadric on the sample) every point keeps its one fit, as reported.
  r.fit_scales = r.tuning.fit_residual > 0.0 ? scales : 1;
  return r;
}

}  // namespace lsproj
