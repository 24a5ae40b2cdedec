#include "engine/spacing.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace lsproj {

double estimate_spacing(const CloudView& cloud, const SpatialIndex& index, std::size_t samples,
                        const std::function<void()>& release_cloud) {
  const std::size_t n = cloud.size();
  if (n < 2 || samples == 0) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, n / samples);
  std::vector<double> nearest;
  for (std::size_t i = 0; i < n; i += stride) {
    const double q[3] = {cloud.x[i], cloud.y[i], cloud.z[i]};
    const double d2 = index.nearest_distinct_squared_distance(q);
    if (std::isfinite(d2)) nearest.push_back(std::sqrt(d2));
    if ((i / stride + 1) % 64 == 0) {  // an out-of-core index and cloud: see auto_params.hpp
      index.release_pages();
      if (release_cloud) release_cloud();
    }
  }
  if (nearest.empty()) return 0.0;
  const auto mid = nearest.begin() + static_cast<std::ptrdiff_t>(nearest.size() / 2);
  std::nth_element(nearest.begin(), mid, nearest.end());
  return *mid;
}

double estimate_spacing(const CloudView& cloud, std::size_t samples) {
  if (cloud.size() < 2) return 0.0;
  return estimate_spacing(cloud, SpatialIndex(cloud), samples);
}

}  // namespace lsproj
