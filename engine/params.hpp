// Parameters of PointLSP (spec §4, §6): scale h, tolerance eps, iteration cap and min-support, with
// the unit-free defaults and the paper preset, and their resolution against a cloud's spacing.
#pragma once

#include <lsproj/params.hpp>

#include <cstddef>
#include <optional>
#include <string>

namespace lsproj {

// How the automatic rule tunes the quadric fit besides the public parameters (docs/fit.md). Every
// member 0 or false: the fit of S_K's own weights at h, as for parameters given by hand.
struct FitTuning {
  // The cloud's median residual variance at h that each point's fit is held to (0: not measured,
  // one scale).
  double fit_residual = 0.0;
  // The h of the quadric's weights on S_K where it is not h (0: S_K's own weights): the LSP's h keeps
  // the min-support nearest points at pass 1 and the fit weighs them with this one ("The m nearest").
  double fit_h = 0.0;
  // Where not 0: how many of S_K's nearest points the per-point choice of scale falls back to where
  // the fit of all of S_K has residuals the noise does not explain ("A grown set and its core").
  std::size_t fit_core = 0;
  // With a core and the normal weights: all of S_K is fitted first only where the core's normals
  // agree with the query's, the core elsewhere ("A larger set where the normals agree").
  bool fit_whole_where_flat = false;
  // The normal weights: each point of S_K weighs as much less as its normal, within normal_radius,
  // turns from the query's, on the scale normal_bandwidth (degrees). 0: not used.
  double normal_radius = 0.0;
  double normal_bandwidth = 0.0;
};

// The parameters as the engine uses them: the public ones and the fit's tuning.
struct EngineParams : ResolvedParams {
  FitTuning tuning;
};

// Makes the automatic choices from the spacing alone (engine/auto_params.hpp makes them from the
// cloud, noise included). `spacing` is only used when the scale is automatic; a zero spacing
// (a single point or only duplicates) falls back to h = 1. Throws std::invalid_argument on values
// out of range (h <= 0, eps < 0, max_iters < 1, non-finite numbers).
EngineParams resolve(const Params& params, double spacing);

}  // namespace lsproj
