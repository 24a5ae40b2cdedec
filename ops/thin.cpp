#include "ops/thin.hpp"

#include <tbb/enumerable_thread_specific.h>

namespace lsproj {

RunStats thin_into(const CloudView& cloud, Cloud& moved, const EngineParams& params,
                   const RunOptions& options, const SpatialIndex* index, FastCounters* counters) {
  std::vector<double> x(cloud.size()), y(cloud.size()), z(cloud.size());
  tbb::enumerable_thread_specific<RunStats> stats;
  project_each(cloud, cloud, params, std::nullopt, options, index, counters,
               [&](std::size_t i, const Projection& r) {
                 x[i] = r.point.x();
                 y[i] = r.point.y();
                 z[i] = r.point.z();
                 stats.local().add(r);
               });
  moved.x = std::move(x);
  moved.y = std::move(y);
  moved.z = std::move(z);
  RunStats total;
  for (const RunStats& s : stats) total.add(s);
  return total;
}

RunStats thin_in_place(Cloud& cloud, const EngineParams& params, const RunOptions& options,
                       const SpatialIndex* index, FastCounters* counters) {
  // Every projection reads the unmodified cloud (the direct evaluation reads it whole), so the moved
  // points go to new columns, which replace the old ones at the end.
  return thin_into(cloud.view(), cloud, params, options, index, counters);
}

}  // namespace lsproj
