#include "ops/thin_out_of_core.hpp"

#include <tbb/enumerable_thread_specific.h>

#include <algorithm>

namespace lsproj {

namespace {

// Resident bytes whatever the subtree size: the process and its libraries, the reader's chunks,
// the input-order buckets' writers, every thread's scratch (its pass-1 rows, ball and
// direct-evaluation columns).
constexpr std::size_t kFixedBytes = (std::size_t{24} << 20) + InputOrder::kWriterBytes;
constexpr std::size_t kThreadBytes = std::size_t{4} << 20;
// Bytes a point of the subtree in hand costs: building (its coordinates and index read, 28 B, its
// permutation, 4 B, and its reordered columns written, 28 B), projecting (its columns and single-precision
// copy read, 41 B, its moved point written, 24 B, the scheduler's order, 12 B), with the pages of its
// neighbours' leaves and a margin; its share of the node tables comes on top (subtree_point_bytes).
constexpr std::size_t kSubtreePointBytes = 192;
constexpr std::size_t kSmallestSubtree = std::size_t{1} << 12;

std::size_t fixed_bytes(int threads) {
  return kFixedBytes + static_cast<std::size_t>(threads) * kThreadBytes;
}

// The node tables are mapped and paged with the subtrees: a subtree holds its share of them.
std::size_t subtree_point_bytes(std::size_t points) {
  const std::size_t n = std::max<std::size_t>(1, points);
  return kSubtreePointBytes + (index_table_bytes(n) + n - 1) / n;
}

}  // namespace

OutOfCorePlan plan_out_of_core(std::size_t points, std::size_t budget, int threads,
                               std::size_t emit_point_bytes) {
  const std::size_t fixed = fixed_bytes(threads), per_point = subtree_point_bytes(points);
  const std::size_t smallest = std::min(points, kSmallestSubtree);
  if (budget < fixed || (budget - fixed) / per_point < smallest) return {};
  const std::size_t free = budget - fixed;
  return {std::min(points, free / per_point),
          std::max<std::size_t>(1, std::min(points, free / emit_point_bytes))};
}

std::size_t planned_out_of_core_bytes(const OutOfCorePlan& plan, std::size_t points, int threads) {
  return fixed_bytes(threads) + plan.subtree_points * subtree_point_bytes(points);
}

std::size_t smallest_out_of_core_budget(std::size_t points, int threads) {
  return fixed_bytes(threads) + std::min(points, kSmallestSubtree) * subtree_point_bytes(points);
}

RunStats project_pieces(const CloudView& cloud, const SpatialIndex& index, const QueryPieces& pieces,
                        const EngineParams& params, const std::optional<Vec3>& direction,
                        const RunOptions& options, FastCounters* counters, FarReads* far,
                        const std::function<void(std::size_t, const Projection&)>& take,
                        const std::function<void(std::size_t, std::size_t)>& piece_done) {
  tbb::enumerable_thread_specific<RunStats> stats;
  const std::size_t step = std::max<std::size_t>(1, pieces.piece);
  for (std::size_t first = 0; first < pieces.count; first += step) {
    const std::size_t n = std::min(step, pieces.count - first);
    RunOptions run = options;
    if (options.progress)
      run.progress = [&, first](std::size_t k, std::size_t) { options.progress(first + k, pieces.count); };
    project_each(cloud, pieces.queries(first, n), params, direction, run, &index, counters,
                 [&, first](std::size_t i, const Projection& r) {
                   take(first + i, r);
                   stats.local().add(r);
                 });
    if (piece_done) piece_done(first, n);
    if (far) {
      const auto [own_begin, own_end] = pieces.own_range(first, n);
      far->pages += index.resident_pages_outside(own_begin, own_end);
    }
    index.release_pages();
    if (pieces.release) pieces.release();
  }
  RunStats total;
  for (const RunStats& s : stats) total.add(s);
  return total;
}

RunStats project_index_range(const CloudView& cloud, const SpatialIndex& index, std::uint32_t begin,
                             std::uint32_t end, std::size_t piece, const EngineParams& params,
                             const RunOptions& options, FastCounters* counters, FarReads* far,
                             const std::function<void()>& release,
                             const std::function<void(std::size_t, const Vec3&)>& take,
                             const std::function<void(std::size_t, std::size_t)>& piece_done) {
  const CloudView points = index.points();
  QueryPieces pieces;
  pieces.count = end - begin;
  pieces.piece = piece;
  pieces.queries = [&](std::size_t first, std::size_t n) {
    return CloudView{points.x.subspan(begin + first, n), points.y.subspan(begin + first, n),
                     points.z.subspan(begin + first, n)};
  };
  pieces.own_range = [&](std::size_t first, std::size_t n) {
    return std::pair(static_cast<std::uint32_t>(begin + first),
                     static_cast<std::uint32_t>(begin + first + n));
  };
  pieces.release = release;
  return project_pieces(
      cloud, index, pieces, params, std::nullopt, options, counters, far,
      [&](std::size_t k, const Projection& r) { take(k, r.point); }, piece_done);
}

RunStats thin_spilled(const PointSpill& spill, const SpatialIndex& index, const OutOfCorePlan& plan,
                      const EngineParams& params, const RunOptions& options, MovedInInputOrder& moved,
                      FastCounters* counters, FarReads* far) {
  const std::size_t n = index.size(),
                    piece = std::max<std::size_t>(1, std::min(kProjectPiece, plan.subtree_points));
  std::vector<double> xyz(3 * std::min(n, piece));  // one piece's moved points: query k at k mod piece
  const RunStats stats = project_index_range(
      spill.columns(), index, 0, static_cast<std::uint32_t>(n), piece, params, options, counters, far,
      [&] { spill.release_pages(); },
      [&](std::size_t k, const Vec3& p) {
        double* slot = xyz.data() + 3 * (k % piece);
        slot[0] = p.x();
        slot[1] = p.y();
        slot[2] = p.z();
      },
      [&](std::size_t first, std::size_t count) {
        const auto order = index.order().subspan(first, count);
        for (std::size_t k = 0; k < count; ++k) moved.put(order[k], xyz.data() + 3 * k);
      });
  moved.finish();
  return stats;
}

MovedInInputOrder::MovedInInputOrder(std::size_t n, const OutOfCorePlan& plan, const std::string& temp_dir)
    : points_(n, 3 * sizeof(double), plan.emit_points, temp_dir) {}

MovedInInputOrder::MovedInInputOrder(const SpatialIndex& index, const MappedBuffer& moved,
                                     const OutOfCorePlan& plan, const std::string& temp_dir)
    : MovedInInputOrder(index.size(), plan, temp_dir) {
  const auto order = index.order();
  const double* xyz = static_cast<const double*>(moved.data());
  constexpr std::size_t kRelease = std::size_t{1} << 22;  // points between dropped pages
  for (std::size_t k = 0; k < order.size(); ++k) {
    put(order[k], xyz + 3 * k);
    if ((k + 1) % kRelease == 0) {
      moved.release();
      index.release_pages();
    }
  }
  finish();
  moved.release();
  index.release_pages();
}

void MovedInInputOrder::read(std::size_t first, std::size_t count, double* x, double* y, double* z) {
  for (std::size_t k = 0; k < count; ++k) {
    const auto* p = static_cast<const double*>(points_.at(first + k));
    x[k] = p[0];
    y[k] = p[1];
    z[k] = p[2];
  }
}

}  // namespace lsproj
