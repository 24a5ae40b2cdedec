#include "ops/thin.hpp"

namespace lsproj {

std::vector<Projection> thin_in_place(Cloud& cloud, const ResolvedParams& params, const RunOptions& options,
                                      const SpatialIndex* index, FastCounters* counters) {
  auto projections =
      project_queries(cloud.view(), cloud.view(), params, std::nullopt, options, index, counters);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    cloud.x[i] = projections[i].point.x();
    cloud.y[i] = projections[i].point.y();
    cloud.z[i] = projections[i].point.z();
  }
  return projections;
}

}  // namespace lsproj
