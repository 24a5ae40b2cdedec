// Parameters of PointLSP (spec §4, §6): scale h, tolerance eps, iteration cap and min-support, with
// the unit-free defaults and the paper preset, and their resolution against a cloud's spacing.
#pragma once

#include "engine/fit.hpp"

#include <cstddef>
#include <optional>
#include <string>

namespace lsproj {

struct Params {
  // Scale h in cloud units. Unset means automatic: scale_factor * spacing (the median distance from
  // a point to its nearest distinct neighbour) where scale_factor is given; otherwise chosen with the
  // support from the cloud's noise (engine/auto_params.hpp). Either way independent of the units.
  std::optional<double> scale;
  std::optional<double> scale_factor;
  // Convergence tolerance on t in cloud units; unset means eps_factor * h. The default 0 never
  // converges by eps: the min-support count ends the iteration (thinning strength as a neighbour
  // count), and the fast path needs no far-field precision for eps-tests (README: defaults).
  std::optional<double> eps;
  double eps_factor = 0.0;
  int max_iters = 100;
  // Stop before the working set would hold fewer than this many points (0: never; spec §6).
  // Unset means automatic: from the cloud's noise, or kFixedMinSupport where the cloud is not seen.
  std::optional<std::size_t> min_support;
  // The surface fitted to the final working set: the paper's weighted mean, or a quadric.
  Fit fit = Fit::quadric;

  // h = 1, eps = 1e-4, 100 passes, no min-support, the mean: the paper exactly (spec §4).
  static Params paper();
};

// The automatic choices where only the spacing is known (resolve with a spacing, not a cloud).
constexpr double kFixedScaleFactor = 4.0;
constexpr std::size_t kFixedMinSupport = 16;

// Parameters with every automatic choice made, as the projections use them.
struct ResolvedParams {
  double h = 1.0;
  double eps = 1e-4;
  int max_iters = 100;
  std::size_t min_support = 0;
  Fit fit = Fit::mean;
  double spacing = 0.0;     // the spacing estimate used (0 when h was given)
  double noise = 0.0;       // the noise estimate the support was chosen for (0 when not estimated)
  bool auto_scale = false;
};

// Makes the automatic choices from the spacing alone (engine/auto_params.hpp makes them from the
// cloud, noise included). `spacing` is only used when the scale is automatic; a zero spacing
// (a single point or only duplicates) falls back to h = 1. Throws std::invalid_argument on values
// out of range (h <= 0, eps < 0, max_iters < 1, non-finite numbers).
ResolvedParams resolve(const Params& params, double spacing);

// Checks a user-given parameter set; returns an empty string or what is wrong.
std::string validate(const Params& params);

}  // namespace lsproj
