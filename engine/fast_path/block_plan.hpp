// Block plans: one walk of the index shared by a block of nearby queries.
#pragma once

#include "engine/fast_path/far_field.hpp"
#include "engine/index.hpp"
#include "kernels/far_field.hpp"

#include <cstdint>
#include <vector>

namespace lsproj {

// The partition of the index shared by a block of nearby queries: the nodes farthest from the
// block's box summed into one local expansion, the nodes well separated from it (for the scale h)
// bounded as wholes per query, and the leaves that are not, weighed.
struct BlockPlan {
  BlockExpansion expansion;
  std::vector<std::uint32_t> near_leaves, far_nodes;
  std::vector<kernels::SingleLeaf> near_single;  // the near leaves as the single-precision kernel reads them
  std::vector<std::uint32_t> stack;
};

// Builds the plan for queries inside the box [lo, hi]. Only a speed-up: any plan gives the same results.
void build_block_plan(const SpatialIndex& index, const Vec3& lo, const Vec3& hi, double h, BlockPlan& plan);

}  // namespace lsproj
