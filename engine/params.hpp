// Parameters of PointLSP (spec §4, §6): scale h, tolerance eps, iteration cap and min-support, with
// the unit-free defaults and the paper preset, and their resolution against a cloud's spacing.
#pragma once

#include <lsproj/params.hpp>

#include <cstddef>
#include <optional>
#include <string>

namespace lsproj {

// Makes the automatic choices from the spacing alone (engine/auto_params.hpp makes them from the
// cloud, noise included). `spacing` is only used when the scale is automatic; a zero spacing
// (a single point or only duplicates) falls back to h = 1. Throws std::invalid_argument on values
// out of range (h <= 0, eps < 0, max_iters < 1, non-finite numbers).
ResolvedParams resolve(const Params& params, double spacing);

}  // namespace lsproj
