// Thinning a cloud larger than memory: the points spilled to temporary files as they stream in
// (engine/out_of_core_index.hpp), the same index built out of core, each top-level subtree's points
// projected in turn with the pages they touched dropped afterwards, and the moved points handed back
// in input order. The bytes equal the in-memory job's: the same tree, parameters and queries.
#pragma once

#include "engine/out_of_core_index.hpp"
#include "engine/scheduler.hpp"

#include <cstddef>
#include <functional>
#include <span>

namespace lsproj {

// Projects the index's points [begin, end) (thinning's queries) onto the cloud and writes each moved
// point's x, y, z to out[3 (k - begin) ...] (k its position in the index's order), in pieces of at
// most kProjectPiece queries with every mapped page dropped in between (the index's, and `release`
// for the caller's), so that the pages their balls read do not pile up. Returns the counts.
inline constexpr std::size_t kProjectPiece = std::size_t{1} << 20;
RunStats project_index_range(const CloudView& cloud, const SpatialIndex& index, std::uint32_t begin,
                             std::uint32_t end, const ResolvedParams& params, const RunOptions& options,
                             FastCounters* counters, const std::function<void()>& release, double* out);

// How an out-of-core job spends its memory budget.
struct OutOfCorePlan {
  std::size_t subtree_points = 0;  // points loaded (index build) or projected at once
  std::size_t emit_points = 0;     // moved points put back into input order at once
};

// The plan for `points` points within `budget` bytes on `threads` threads; subtree_points = 0 where
// the budget is too small even out of core.
OutOfCorePlan plan_out_of_core(std::size_t points, std::size_t budget, int threads);
// The peak a plan is sized for (its resident tree and buffers, and one subtree in hand).
std::size_t planned_out_of_core_bytes(const OutOfCorePlan& plan, std::size_t points, int threads);
// The smallest budget plan_out_of_core accepts for that many points.
std::size_t smallest_out_of_core_budget(std::size_t points, int threads);

// The moved points of the spilled cloud (index built over it by build_out_of_core_index), every
// point projected onto the whole cloud in index order. Returns the projections' counts; `moved`
// (3 x index.size() doubles: x, y, z per point, in the index's order) receives them, its pages
// dropped between pieces like the index's and the spill's.
RunStats thin_spilled(const PointSpill& spill, const SpatialIndex& index, const ResolvedParams& params,
                      const RunOptions& options, const MappedBuffer& moved, FastCounters* counters);

// The moved points in input order, read sequentially: bucketed by input index through a temporary
// file, `plan.emit_points` points of them in memory at a time.
class MovedInInputOrder {
 public:
  // `moved`: x, y, z per point in the index's order (thin_spilled's output).
  MovedInInputOrder(const SpatialIndex& index, const MappedBuffer& moved, const OutOfCorePlan& plan,
                    const std::string& temp_dir);
  // Input points [first, first + count) into x, y, z; calls go through the points in order.
  void read(std::size_t first, std::size_t count, double* x, double* y, double* z);

 private:
  void load(std::size_t bucket);
  std::size_t n_, per_, buckets_, loaded_ = static_cast<std::size_t>(-1);
  TempFile file_;
  std::vector<double> slots_;  // x, y, z of the loaded bucket's points
};

}  // namespace lsproj
