#include "engine/fast_path/block_plan.hpp"

#include "engine/fast_path/bound_math.hpp"

namespace lsproj {

using namespace detail;

void build_block_plan(const SpatialIndex& index, const Vec3& lo, const Vec3& hi, double h, BlockPlan& plan) {
  plan.expansion.reset(lo, hi, h, index.origin());
  plan.near_leaves.clear();
  plan.near_single.clear();
  plan.far_nodes.clear();
  plan.stack.assign(1, 0);
  const SeparationTest well_separated(1.0 / (h * h), kOpenTolerance);
  const SinglePoints single = index.single();
  while (!plan.stack.empty()) {
    const std::uint32_t i = plan.stack.back();
    plan.stack.pop_back();
    const IndexNode& nd = index.nodes()[i];
    if (nd.end == nd.begin) continue;
    const double d2 = box_to_box_squared_distance(nd, lo, hi);
    if (d2 > 0.0 && plan.expansion.accepts(nd, d2, kExpansionTolerance)) {
      plan.expansion.add(nd, i, d2);
    } else if (d2 > 0.0 && well_separated(nd, d2)) {
      plan.far_nodes.push_back(i);
    } else if (index.is_leaf(i)) {
      plan.near_leaves.push_back(i);
      if (single.available) plan.near_single.push_back(single.leaves[i - index.first_leaf()]);
    } else {
      plan.stack.push_back(2 * i + 2);
      plan.stack.push_back(2 * i + 1);
    }
  }
}

}  // namespace lsproj
