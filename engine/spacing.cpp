#include "engine/spacing.hpp"

#include "engine/kdtree.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace lsproj {

double estimate_spacing(const CloudView& cloud, std::size_t samples) {
  const std::size_t n = cloud.size();
  if (n < 2 || samples == 0) return 0.0;
  CloudAdaptor adaptor{cloud};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();

  const std::size_t stride = std::max<std::size_t>(1, n / samples);
  std::vector<double> nearest;
  std::vector<std::size_t> idx;
  std::vector<double> d2;
  for (std::size_t i = 0; i < n; i += stride) {
    const double q[3] = {cloud.x[i], cloud.y[i], cloud.z[i]};
    // Duplicates sit at distance 0: widen the search until a distinct neighbour shows up.
    // The search stops at kMaxK neighbours: a point with that many duplicates counts as isolated.
    constexpr std::size_t kMaxK = 2048;
    for (std::size_t k = 8;; k *= 4) {
      k = std::min({k, n, kMaxK});
      idx.resize(k);
      d2.resize(k);
      const std::size_t found = tree.knnSearch(q, k, idx.data(), d2.data());
      const auto it = std::find_if(d2.begin(), d2.begin() + found, [](double v) { return v > 0.0; });
      if (it != d2.begin() + found) {
        nearest.push_back(std::sqrt(*it));
        break;
      }
      if (k == n || k == kMaxK) break;
    }
  }
  if (nearest.empty()) return 0.0;
  const auto mid = nearest.begin() + nearest.size() / 2;
  std::nth_element(nearest.begin(), mid, nearest.end());
  return *mid;
}

}  // namespace lsproj
