// Thinning (spec §5.1): every point moves to its projection onto the original cloud. All
// projections read the unmodified cloud; the points move only once every projection is known.
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/scheduler.hpp"

#include <vector>

namespace lsproj {

// Projects each point of `cloud` onto `cloud`, then moves it there. Returns the projections'
// counts; the projections themselves are not kept (the job holds only the moved coordinates on top
// of the cloud and its index). `index` and `counters` are as for project_queries.
RunStats thin_in_place(Cloud& cloud, const EngineParams& params, const RunOptions& options,
                       const SpatialIndex* index = nullptr, FastCounters* counters = nullptr);
// The same with the moved points written to `moved` (its coordinates resized to the cloud's).
RunStats thin_into(const CloudView& cloud, Cloud& moved, const EngineParams& params,
                   const RunOptions& options, const SpatialIndex* index = nullptr,
                   FastCounters* counters = nullptr);

}  // namespace lsproj
