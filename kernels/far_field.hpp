// Interval bounds of far nodes' shares of c0 and c for one query, a batch of nodes at a time: the
// first-order bounds of each node's box intersected with its third-order multipole's Taylor bounds.
#pragma once

#include "kernels/weights.hpp"

#include <cstddef>
#include <cstdint>
#include <span>

namespace lsproj::kernels {

// Per-node data, one record per index node (engine/index builds them; a node's fields together,
// for the kernel's gathers). Means are relative to the index's origin; scatter is
// sum (p - mean)(p - mean)^T as xx, xy, xz, yy, yz, zz; third is sum (p - mean)^(x3) as xxx, xxy,
// xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz; fourth bounds sum |p - mean|^4; spread bounds every
// |p - mean|; origin_reach is sum over axes of the box's farthest |corner - origin|.
struct NodeRecord {
  double lo[3], hi[3], mean[3];
  double count;
  double scatter[6];
  double third[10];
  double fourth;
  double spread, origin_reach;
};

// One output row per bounded node. A row is a bound only where dmin2 (the squared distance from the
// query to the node's box, computed as index.hpp's box_min_squared_distance) exceeds the squared
// radius of the query's gathered ball (engine/fast_lsp); other rows hold no meaning.
// A node's exact share of c = sum alpha_i (p_i - q) lies in c_mid + [-c_box, c_box] (per axis) +
// a ball of radius c_ball: the Taylor remainder bounds a vector's length, which t_1 = |m| reads
// more tightly than a box of that half-width on every axis.
struct NodeBoundColumns {
  double* dmin2;
  double* c0_lo;
  double* c0_hi;
  double* c_mid[3];
  double* c_box[3];
  double* c_ball;
  double* magnitude[3];  // bounds sum alpha_i |p_i - q| per axis (the rounding pads' measure)
};

// The query: its point, the index's origin and the weight scale.
struct FarQuery {
  double q[3];
  double origin[3];
  WeightScale scale;
};

// Rows are written in whole batches: each output column needs room for nodes.size() rounded up to a
// multiple of kBoundBatch (the rows past nodes.size() are scratch).
inline constexpr std::size_t kBoundBatch = 8;

// The sums of the rows that are bounds (dmin2 > r2), in 8 logical lanes combined in a fixed tree as
// the weight kernels sum (the same bits on every set); count is their number.
struct NodeBoundTotals {
  double c0_lo = 0.0, c0_hi = 0.0;
  double c_mid[3] = {0.0, 0.0, 0.0}, c_box[3] = {0.0, 0.0, 0.0}, c_ball = 0.0, magnitude[3] = {0.0, 0.0, 0.0};
  std::size_t count = 0;
};

// Writes row k of `out` for node nodes[k]: its box distance, the sets holding its exact shares of
// c0 (an interval) and of c (box plus ball), and the magnitude bound; returns the totals of the rows
// beyond the squared radius r2 (the caller's ball). The same bits on every instruction set.
NodeBoundTotals far_node_bounds(std::span<const NodeRecord> records, std::span<const std::uint32_t> nodes,
                                const FarQuery& query, double r2, const NodeBoundColumns& out);

}  // namespace lsproj::kernels
