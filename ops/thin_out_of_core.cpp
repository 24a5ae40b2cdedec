#include "ops/thin_out_of_core.hpp"

#include <tbb/enumerable_thread_specific.h>

#include <algorithm>

namespace lsproj {

namespace {

// Resident bytes beyond the tree's: the process and its libraries, the reader's chunks, every
// thread's scratch (its pass-1 rows, ball and direct-evaluation columns).
constexpr std::size_t kFixedBytes = std::size_t{24} << 20;
constexpr std::size_t kThreadBytes = std::size_t{4} << 20;
// Bytes a point of the subtree in hand costs: building (its record loaded, 32 B, its permutation,
// and its reordered columns written, 28 B), projecting (its columns and single-precision copy read,
// 41 B, its moved point written, 24 B, the scheduler's order, 12 B), with the pages of its
// neighbours' leaves and a margin.
constexpr std::size_t kSubtreePointBytes = 192;
// A point put back into input order: its slot (24 B), and the bucket pass's pages of the moved and
// order columns (28 B) where one bucket holds every point.
constexpr std::size_t kEmitPointBytes = 56;
constexpr std::size_t kSmallestSubtree = std::size_t{1} << 12;

std::size_t resident_bytes(std::size_t points, int threads) {
  return resident_index_bytes(points) + kFixedBytes + static_cast<std::size_t>(threads) * kThreadBytes;
}

struct BucketEntry {
  std::uint32_t id, pad;
  double p[3];
};

}  // namespace

OutOfCorePlan plan_out_of_core(std::size_t points, std::size_t budget, int threads) {
  const std::size_t fixed = resident_bytes(points, threads);
  const std::size_t smallest = std::min(points, kSmallestSubtree);
  if (budget < fixed || (budget - fixed) / kSubtreePointBytes < smallest) return {};
  const std::size_t free = budget - fixed;
  return {std::min(points, free / kSubtreePointBytes),
          std::max<std::size_t>(1, std::min(points, free / kEmitPointBytes))};
}

std::size_t planned_out_of_core_bytes(const OutOfCorePlan& plan, std::size_t points, int threads) {
  return resident_bytes(points, threads) + plan.subtree_points * kSubtreePointBytes;
}

std::size_t smallest_out_of_core_budget(std::size_t points, int threads) {
  return resident_bytes(points, threads) + std::min(points, kSmallestSubtree) * kSubtreePointBytes;
}

RunStats project_index_range(const CloudView& cloud, const SpatialIndex& index, std::uint32_t begin,
                             std::uint32_t end, const ResolvedParams& params, const RunOptions& options,
                             FastCounters* counters, const std::function<void()>& release, double* out) {
  const CloudView points = index.points();
  tbb::enumerable_thread_specific<RunStats> stats;
  for (std::size_t first = begin; first < end; first += kProjectPiece) {
    const std::size_t n = std::min<std::size_t>(kProjectPiece, end - first);
    const CloudView queries{points.x.subspan(first, n), points.y.subspan(first, n),
                            points.z.subspan(first, n)};
    RunOptions run = options;
    if (options.progress)
      run.progress = [&, first](std::size_t k, std::size_t) {
        options.progress(first - begin + k, end - begin);
      };
    double* piece = out + 3 * (first - begin);
    project_each(cloud, queries, params, std::nullopt, run, &index, counters,
                 [&](std::size_t i, const Projection& r) {
                   piece[3 * i] = r.point.x();
                   piece[3 * i + 1] = r.point.y();
                   piece[3 * i + 2] = r.point.z();
                   stats.local().add(r);
                 });
    index.release_pages();
    if (release) release();
  }
  RunStats total;
  for (const RunStats& s : stats) total.add(s);
  return total;
}

RunStats thin_spilled(const PointSpill& spill, const SpatialIndex& index, const ResolvedParams& params,
                      const RunOptions& options, const MappedBuffer& moved, FastCounters* counters) {
  return project_index_range(
      spill.columns(), index, 0, static_cast<std::uint32_t>(index.size()), params, options, counters,
      [&] {
        spill.release_pages();
        moved.release();
      },
      static_cast<double*>(moved.data()));
}

MovedInInputOrder::MovedInInputOrder(const SpatialIndex& index, const MappedBuffer& moved,
                                     const OutOfCorePlan& plan, const std::string& temp_dir)
    : n_(index.size()), per_(std::max<std::size_t>(1, std::min(plan.emit_points, index.size()))) {
  buckets_ = (n_ + per_ - 1) / per_;
  const auto order = index.order();
  const double* xyz = static_cast<const double*>(moved.data());
  if (buckets_ == 1) {  // one bucket: scattered in memory directly
    slots_.resize(3 * n_);
    for (std::size_t k = 0; k < n_; ++k)
      std::copy_n(xyz + 3 * k, 3, slots_.data() + 3 * std::size_t{order[k]});
    loaded_ = 0;
  } else {
    // Bucket b holds the points of input indices [b per, (b + 1) per): exactly that many, so each
    // has its fixed region of the file.
    file_ = TempFile(temp_dir, std::uint64_t{n_} * sizeof(BucketEntry));
    std::vector<std::unique_ptr<TempWriter>> writers;
    for (std::size_t b = 0; b < buckets_; ++b)
      writers.push_back(
          std::make_unique<TempWriter>(file_, std::uint64_t{b} * per_ * sizeof(BucketEntry), 1 << 16));
    constexpr std::size_t kRelease = std::size_t{1} << 22;  // points between dropped pages
    for (std::size_t k = 0; k < n_; ++k) {
      const BucketEntry e{order[k], 0, {xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]}};
      writers[order[k] / per_]->append(&e, sizeof e);
      if ((k + 1) % kRelease == 0) {
        moved.release();
        index.release_pages();
      }
    }
    for (auto& w : writers) w->flush();
  }
  moved.release();
  index.release_pages();
}

void MovedInInputOrder::load(std::size_t bucket) {
  const std::size_t first = bucket * per_, count = std::min(per_, n_ - first);
  slots_.resize(3 * count);
  constexpr std::size_t kPiece = std::size_t{1} << 16;  // entries read at a time
  std::vector<BucketEntry> entries(std::min(count, kPiece));
  for (std::size_t at = 0; at < count; at += kPiece) {
    const std::size_t m = std::min(kPiece, count - at);
    file_.read_at((std::uint64_t{first} + at) * sizeof(BucketEntry), entries.data(), m * sizeof(BucketEntry));
    for (std::size_t k = 0; k < m; ++k)
      std::copy_n(entries[k].p, 3, slots_.data() + 3 * (entries[k].id - first));
  }
  loaded_ = bucket;
}

void MovedInInputOrder::read(std::size_t first, std::size_t count, double* x, double* y, double* z) {
  for (std::size_t k = 0; k < count; ++k) {
    const std::size_t i = first + k, bucket = i / per_;
    if (bucket != loaded_) load(bucket);
    const double* p = slots_.data() + 3 * (i - bucket * per_);
    x[k] = p[0];
    y[k] = p[1];
    z[k] = p[2];
  }
}

}  // namespace lsproj
