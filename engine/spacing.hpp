// Spacing of a cloud: the median distance from a point to its nearest distinct neighbour, over a
// deterministic sample. It sets the automatic scale h, so it must scale exactly with the units.
#pragma once

#include <functional>

#include <lsproj/cloud.hpp>
#include "engine/index.hpp"

#include <cstddef>

namespace lsproj {

// Median over up to `samples` points of the cloud (evenly strided in its order, so deterministic)
// of the distance to the nearest point at a non-zero distance, searched in `index` (built over
// the same cloud). 0 for clouds with fewer than two distinct points.
// (release_cloud: as for resolve in engine/auto_params.hpp.)
double estimate_spacing(const CloudView& cloud, const SpatialIndex& index, std::size_t samples = 4096,
                        const std::function<void()>& release_cloud = {});

// The same, building the index first.
double estimate_spacing(const CloudView& cloud, std::size_t samples = 4096);

}  // namespace lsproj
