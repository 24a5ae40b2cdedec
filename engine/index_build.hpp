// The steps of building a SpatialIndex, shared by the in-memory build (engine/index.cpp) and the
// out-of-core one (engine/out_of_core/out_of_core_index.cpp), so that both give the same nodes and columns.
#pragma once

#include "engine/index.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lsproj::detail {

// Depth of the perfect binary tree whose leaves hold at most leaf_size points when every split
// halves a range (sizes at one depth differ by at most one, so all leaves share the last level).
std::size_t tree_depth(std::size_t n, std::size_t leaf_size);

// A subtree's points in any order: coordinate columns, and their original indices (null: a point's
// position is its index).
struct SplitPoints {
  const double* col[3];
  const std::uint32_t* ids = nullptr;
  std::size_t stride = 1;  // doubles from one point's coordinate to the next's (3: interleaved)
  std::uint32_t id(std::uint32_t k) const { return ids ? ids[k] : k; }
  double coord(int axis, std::uint32_t k) const { return col[axis][k * stride]; }
};

// The axis a node splits on: the longest of its points' box (the first of equal ones).
int split_axis(const double lo[3], const double hi[3]);

// Where a node's range [begin, end) splits between its children: the left child holds the lower
// half, so every node's range follows from the root's.
constexpr std::uint32_t split_position(std::uint32_t begin, std::uint32_t end) {
  return begin + (end - begin) / 2;
}

// Orders `perm` (positions in pts) as the subtree rooted at `node` holds them: each node split at
// the median of its range along split_axis under the order (coordinate, id), each leaf in id order.
// Sets the subtree's nodes' ranges to base + position. In parallel on the calling arena.
void split_subtree(const SplitPoints& pts, std::span<std::uint32_t> perm, std::size_t node,
                   std::uint32_t base, std::size_t first_leaf, std::span<IndexNode> nodes);

// Box, sums and moments of the subtree's leaves from the reordered columns (in parallel), then of
// its inner nodes from their children.
void summarize_subtree(std::span<IndexNode> nodes, std::size_t root, std::size_t first_leaf,
                       const CloudView& reordered, const Vec3& origin);

// Inner nodes of the subtree at `root` from their children, deepest first, above the level whose
// first heap id is `level_first` (the tree's first leaf: every inner node of the subtree).
void merge_above(std::span<IndexNode> nodes, std::size_t root, std::size_t level_first, const Vec3& origin);

}  // namespace lsproj::detail
