#include "engine/fast_path/single_leaves.hpp"

#include <cmath>

namespace lsproj {

SingleLeaves::SingleLeaves(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                           double r2, std::vector<kernels::SingleLeaf>& pending,
                           std::vector<std::uint32_t>& held)
    : points_(index.single()), pending_(pending), held_(held) {
  clear();
  const double k = scale.inv_r2 / (points_.scale * points_.scale);
  available_ = points_.available && k >= 1e-30 && k <= 1e30 && scale.bias >= 1e-30;
  if (!available_) return;  // (k may not even fit a float)
  query_ = {
      {q[0], q[1], q[2]}, r2, scale, points_.scale, static_cast<float>(k), static_cast<float>(scale.bias)};
}

bool SingleLeaves::add(std::uint32_t node) {
  if (!available_) return false;
  pending_.push_back(points_.leaves[node - points_.leaves.front().node]);
  return true;
}

SingleSums SingleLeaves::take(std::vector<std::uint32_t>& others) {
  const SingleSums s = take(pending_, others);
  pending_.clear();
  return s;
}

SingleSums SingleLeaves::take(std::span<const kernels::SingleLeaf> leaves,
                              std::vector<std::uint32_t>& others) {
  SingleSums out;
  others.resize(leaves.size());
  if (!available_) {
    for (std::size_t k = 0; k < leaves.size(); ++k) others[k] = leaves[k].node;
    return out;
  }
  const std::size_t held = held_.size();
  held_.resize(held + leaves.size());
  const kernels::SingleResult r =
      kernels::single_moments(points_.x, points_.y, points_.z, points_.stride, leaves, query_,
                              std::span(held_).subspan(held), others);
  held_.resize(held + r.summed);
  others.resize(r.others);
  if (r.summed == 0) return out;
  const kernels::SingleBound b =
      kernels::single_moments_bound(points_.stride, r.summed, std::sqrt(r.ratio2) * (1 + 1e-12));
  const double unscale = 1.0 / points_.scale;  // a power of two: exact
  const double c0_hi = r.m.c0 * (1 + b.c0_rel);
  const double reach = std::sqrt(r.reach[0] * r.reach[0] + r.reach[1] * r.reach[1] + r.reach[2] * r.reach[2]);
  out.leaves = r.summed;
  out.c0 = r.m.c0;
  out.c0_error = r.m.c0 * b.c0_rel;
  const double c[3] = {r.m.cx, r.m.cy, r.m.cz};
  for (int a = 0; a < 3; ++a) {
    out.c[a] = c[a] * unscale;
    out.c_error[a] =
        c0_hi * (b.moment_rel * r.reach[a] + b.position * reach) * (1 + 1e-9) + b.absolute * unscale;
    out.magnitude[a] = c0_hi * r.reach[a] * (1 + 1e-9);
  }
  return out;
}

void SingleLeaves::clear() {
  pending_.clear();
  held_.clear();
}

}  // namespace lsproj
