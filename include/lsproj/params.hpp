// What a projection is asked to do (Params: scale, tolerance, passes, min-support, fit, with the
// library's automatic defaults), what it did with them once resolved against a cloud
// (ResolvedParams), and how a call runs (RunOptions: threads, the exact path, progress).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace lsproj {

// The surface fitted to a query's final working set: the paper's weighted mean p* (spec §3), or a
// weighted height quadric the query is projected onto (docs/fit.md).
enum class Fit : std::uint8_t { mean = 0, quadric = 1 };
const char* name_of(Fit f);
std::optional<Fit> parse_fit(std::string_view name);

struct Params {
  // Scale h in cloud units. Unset means automatic: scale_factor * spacing (the median distance from
  // a point to its nearest distinct neighbour) where scale_factor is given; otherwise chosen with the
  // support from the cloud's noise (docs/fit.md). Either way independent of the units.
  std::optional<double> scale;
  std::optional<double> scale_factor;
  // Convergence tolerance on t in cloud units; unset means eps_factor * h. The default 0 never
  // converges by eps: the min-support count ends the iteration (thinning strength as a neighbour
  // count), and the fast path needs no far-field precision for eps-tests (docs/parameters.md).
  std::optional<double> eps;
  double eps_factor = 0.0;
  int max_iters = 100;
  // Stop before the working set would hold fewer than this many points (0: never; spec §6).
  // Unset means automatic: from the cloud's noise, or kFixedMinSupport where the cloud is not seen.
  std::optional<std::size_t> min_support;
  // The surface fitted to the final working set: the paper's weighted mean, or a quadric.
  Fit fit = Fit::quadric;
  // Scales the quadric may choose from per point (h, h / sqrt 2, h / 2, ...: the largest whose fit's
  // residuals the cloud's noise explains). Unset means automatic: kAutoFitScales where the cloud is
  // seen, 1 where it is not (the reference residual is measured on the cloud).
  std::optional<int> fit_scales;
  // Whether the quadric may weigh S_K's points by their normals where the noise is low
  // (docs/fit.md, "Normal weights"); they are used only where the support follows the noise.
  bool normal_weights = true;

  // h = 1, eps = 1e-4, 100 passes, no min-support, the mean: the paper exactly (spec §4).
  static Params paper();
};

// The automatic choices where only the spacing is known (resolve with a spacing, not a cloud).
constexpr double kFixedScaleFactor = 4.0;
constexpr std::size_t kFixedMinSupport = 16;
constexpr int kAutoFitScales = 3;
constexpr int kMaxFitScales = 8;

// Parameters with every automatic choice made, as the projections use them (how the automatic rule
// tunes the fit besides is the engine's own, in the report's params). Its defaults are the library's
// where they need no cloud (those of resolve(Params{}, 0): h = 1 stands for the scale).
struct ResolvedParams {
  double h = 1.0;
  double eps = 0.0;
  int max_iters = 100;
  std::size_t min_support = kFixedMinSupport;
  Fit fit = Fit::quadric;
  double spacing = 0.0;  // the spacing estimate used (0 when h was given)
  double noise = 0.0;    // the noise estimate the support was chosen for (0 when not estimated)
  // The quadric's per-point choice of scale (docs/fit.md): how many scales (h, h / sqrt 2, h / 2,
  // ...) it chooses from; 1 for the fit of S_K's own weights.
  int fit_scales = 1;
  bool auto_scale = false;
};

// Checks a user-given parameter set; returns an empty string or what is wrong.
std::string validate(const Params& params);

struct RunOptions {
  int threads = 0;               // 0: all hardware threads
  std::size_t block_size = 256;  // queries per task
  bool exact = false;            // the direct evaluation for every query (on the index's points, no bounds)
  // Called about twice a second with (queries done, total), never concurrently, and once at the end.
  std::function<void(std::size_t, std::size_t)> progress;
  // Where set, read between blocks of queries: once true, the run stops and throws Cancelled.
  const std::atomic<bool>* cancel = nullptr;
  bool cancelled() const { return cancel && cancel->load(std::memory_order_relaxed); }
};

}  // namespace lsproj
