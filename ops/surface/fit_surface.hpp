// Scan to CAD surface (docs/surface.md): the boundary's Coons patch as the first dynamic base
// surface (DBS), the DBS moved onto the cloud by LSP round after round, the cloud's points inside the
// boundary parameterized on it, and a least-squares B-spline surface with fairing fitted to them,
// its net chosen by generalized cross-validation, with parameter correction.
#pragma once

#include <lsproj/operations.hpp>
#include "engine/index.hpp"
#include "engine/params.hpp"

namespace lsproj {

SurfaceResult fit_surface_on(const CloudView& cloud, const std::vector<Vec3>& boundary,
                             const EngineParams& params, const SurfaceOptions& options, const RunOptions& run,
                             const SpatialIndex* index = nullptr);

// What fit_surface_on checks of the options; throws std::invalid_argument naming the option.
void check_surface_options(const SurfaceOptions& options);

}  // namespace lsproj
