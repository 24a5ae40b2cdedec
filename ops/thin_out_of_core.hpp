// Thinning a cloud larger than memory: the points spilled to temporary files as they stream in
// (engine/out_of_core/out_of_core_index.hpp), the same index built out of core, each top-level subtree's
// points projected in turn with the pages they touched dropped afterwards, and the moved points handed back
// in input order. The bytes equal the in-memory job's: the same tree, parameters and queries.
#pragma once

#include "engine/out_of_core/input_order.hpp"
#include "engine/out_of_core/out_of_core_index.hpp"
#include "engine/scheduler.hpp"

#include <cstddef>
#include <functional>
#include <optional>
#include <span>

namespace lsproj {

// Queries projected a piece at a time out of a larger set, so that the pages their balls read do
// not pile up: between pieces every mapped page is dropped (the index's, and the caller's through
// `release`).
inline constexpr std::size_t kProjectPiece = std::size_t{1} << 20;
struct QueryPieces {
  std::size_t count = 0;              // queries in all
  std::size_t piece = kProjectPiece;  // the most at once
  // The coordinates of queries [first, first + n), valid until the next call.
  std::function<CloudView(std::size_t first, std::size_t n)> queries;
  // The range of the index's order those queries lie in: pages outside it are far reads.
  std::function<std::pair<std::uint32_t, std::uint32_t>(std::size_t first, std::size_t n)> own_range;
  std::function<void()> release;
};
// What out-of-core projection read beyond its pieces' own ranges.
struct FarReads {
  std::size_t pages = 0;  // pages of the index's coordinate columns read outside a piece's own range
};
// Projects every query (DP along *direction where given) through the fast path over `index`, handing
// each result to take(query, result) from the worker threads (distinct queries concurrently) and
// calling piece_done(first, n) on the calling thread once a piece's results are all taken.
RunStats project_pieces(const CloudView& cloud, const SpatialIndex& index, const QueryPieces& pieces,
                        const EngineParams& params, const std::optional<Vec3>& direction,
                        const RunOptions& options, FastCounters* counters, FarReads* far,
                        const std::function<void(std::size_t, const Projection&)>& take,
                        const std::function<void(std::size_t, std::size_t)>& piece_done = {});

// Thinning's queries: the index's points [begin, end) projected onto the cloud in pieces of at most
// `piece`, each moved point handed to take(k - begin, point) (k its position in the index's order)
// from the worker threads, and piece_done(first, n) called as in project_pieces.
RunStats project_index_range(const CloudView& cloud, const SpatialIndex& index, std::uint32_t begin,
                             std::uint32_t end, std::size_t piece, const EngineParams& params,
                             const RunOptions& options, FastCounters* counters, FarReads* far,
                             const std::function<void()>& release,
                             const std::function<void(std::size_t, const Vec3&)>& take,
                             const std::function<void(std::size_t, std::size_t)>& piece_done = {});

// How an out-of-core job spends its memory budget.
struct OutOfCorePlan {
  std::size_t subtree_points = 0;  // points loaded (index build) or projected at once
  std::size_t emit_points = 0;     // moved points put back into input order at once
};

// A thinned point put back into input order: its slot (24 B), and the bucket pass's pages of the
// moved and order columns (28 B) where one bucket holds every point.
inline constexpr std::size_t kEmitPointBytes = 56;
// The plan for `points` points within `budget` bytes on `threads` threads, `emit_point_bytes` per
// result put back into input order; subtree_points = 0 where the budget is too small even out of core.
OutOfCorePlan plan_out_of_core(std::size_t points, std::size_t budget, int threads,
                               std::size_t emit_point_bytes = kEmitPointBytes);
// The peak a plan is sized for (its resident tree and buffers, and one subtree in hand).
std::size_t planned_out_of_core_bytes(const OutOfCorePlan& plan, std::size_t points, int threads);
// The smallest budget plan_out_of_core accepts for that many points.
std::size_t smallest_out_of_core_budget(std::size_t points, int threads);

// The moved points in input order, read sequentially (engine/out_of_core/input_order.hpp), `plan.emit_points`
// points of them in memory at a time.
class MovedInInputOrder {
 public:
  // n points, put() in any order, then finish().
  MovedInInputOrder(std::size_t n, const OutOfCorePlan& plan, const std::string& temp_dir);
  // `moved`: x, y, z per point in the index's order (a part's results), finished.
  MovedInInputOrder(const SpatialIndex& index, const MappedBuffer& moved, const OutOfCorePlan& plan,
                    const std::string& temp_dir);
  void put(std::size_t id, const double xyz[3]) { points_.put(id, xyz); }
  void finish() { points_.finish(); }
  // Input points [first, first + count) into x, y, z; calls go through the points in order.
  void read(std::size_t first, std::size_t count, double* x, double* y, double* z);

 private:
  InputOrder points_;
};

// The moved points of the spilled cloud (index built over it by build_out_of_core_index), every
// point projected onto the whole cloud in index order, at most plan.subtree_points at a time, each
// piece's put into `moved` by input index once it is done (then finished). Returns the projections'
// counts.
RunStats thin_spilled(const PointSpill& spill, const SpatialIndex& index, const OutOfCorePlan& plan,
                      const EngineParams& params, const RunOptions& options, MovedInInputOrder& moved,
                      FastCounters* counters, FarReads* far);

}  // namespace lsproj
