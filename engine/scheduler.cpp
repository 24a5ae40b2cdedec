#include "engine/scheduler.hpp"

#include <lsproj/errors.hpp>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>
#include <stdexcept>

namespace lsproj {

int thread_count(const RunOptions& o) {
  return o.threads > 0 ? o.threads : tbb::info::default_concurrency();
}

namespace {

// Spreads the low 21 bits of v to every third bit.
std::uint64_t spread_bits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace

std::vector<std::uint32_t> spatial_order(const CloudView& queries) {
  const std::size_t n = queries.size();
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  if (n < 2) return order;
  Vec3 lo = queries.point(0), hi = lo;
  for (std::size_t i = 1; i < n; ++i) {
    lo = lo.cwiseMin(queries.point(i));
    hi = hi.cwiseMax(queries.point(i));
  }
  // One scale for the three axes (cubic cells): on a flat scan its thin axis, scaled to its own
  // extent, would take as many bits of the code as the wide ones and scatter neighbours along the curve.
  const Vec3 extent = Vec3::Constant(std::max((hi - lo).maxCoeff(), 1e-300));
  std::vector<std::uint64_t> code(n);
  // In parallel (in the caller's arena): with many threads a serial sort would cap the scaling.
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    std::uint64_t c = 0;
    for (int a = 0; a < 3; ++a) {
      const double f = (queries.point(i)[a] - lo[a]) / extent[a];
      c |= spread_bits(static_cast<std::uint64_t>(std::clamp(f, 0.0, 1.0) * 2097151.0)) << a;
    }
    code[i] = c;
  });
  // A total order (ties by index): the same result whatever the sort's schedule.
  tbb::parallel_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return code[a] < code[b] || (code[a] == code[b] && a < b);
  });
  return order;
}

void for_each_block(std::size_t n, const RunOptions& options,
                    const std::function<void(std::size_t, std::size_t)>& body) {
  tbb::task_arena arena(thread_count(options));
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, std::max<std::size_t>(1, options.block_size)),
        [&](const tbb::blocked_range<std::size_t>& r) {
          if (!options.cancelled()) body(r.begin(), r.end());
        },
        tbb::simple_partitioner());
  });
  if (options.cancelled()) throw Cancelled();
}

SpatialIndex build_index(const CloudView& cloud, const RunOptions& options) {
  tbb::task_arena arena(thread_count(options));
  return arena.execute([&] { return SpatialIndex(cloud); });
}

std::vector<Projection> project_queries(const CloudView& cloud, const CloudView& queries,
                                        const EngineParams& params, const std::optional<Vec3>& direction,
                                        const RunOptions& options, const SpatialIndex* index,
                                        FastCounters* counters) {
  std::vector<Projection> results(queries.size());
  project_each(cloud, queries, params, direction, options, index, counters,
               [&results](std::size_t i, const Projection& r) { results[i] = r; });
  return results;
}

void project_each(const CloudView& cloud, const CloudView& queries, const EngineParams& params,
                  const std::optional<Vec3>& direction, const RunOptions& options, const SpatialIndex* index,
                  FastCounters* counters, const std::function<void(std::size_t, const Projection&)>& take) {
  const std::size_t n = queries.size();
  if (n == 0) return;
  if (cloud.size() == 0) throw std::invalid_argument("cannot project onto an empty cloud");
  // The direct evaluation too runs on the index's points: its sets are then in the order the fast
  // path gathers them in, so both give the same bits (engine/fast_path/s2_ball.hpp).
  std::optional<SpatialIndex> own_index;
  if (!index) index = &own_index.emplace(build_index(cloud, options));
  const CloudView points = index->points();
  const bool fast = !options.exact;
  std::optional<Vec3> unit;
  if (direction) {
    const double len = direction->norm();
    if (!(std::isfinite(len) && len > 0.0))
      throw std::invalid_argument("projection direction must be finite and non-zero");
    unit = *direction / len;
  }
  tbb::task_arena arena(thread_count(options));
  const auto order = arena.execute([&] { return spatial_order(queries); });
  // The points' normals, once, where the fit weighs by them.
  const PointNormals normals =
      params.fit != Fit::mean && params.tuning.normal_bandwidth > 0.0
          ? arena.execute([&] { return index->point_normals(params.tuning.normal_radius); })
          : PointNormals{};

  struct Scratch {
    DirectScratch direct;
    FastScratch fast;
    BlockPlan plan;
    FastCounters counters;
    Projection result;
  };
  // With eps > 0 pass 1 needs the far field tightly, and nearby queries share its partition:
  // groups of kGroup Morton-consecutive queries get one plan (results do not depend on it).
  constexpr std::size_t kGroup = 32;
  const bool plans = fast && params.eps > 0.0;
  tbb::enumerable_thread_specific<Scratch> scratch;
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  auto last_report = std::chrono::steady_clock::now();
  const std::size_t block = std::max<std::size_t>(1, options.block_size);

  auto body = [&](const tbb::blocked_range<std::size_t>& range) {
    if (options.cancelled()) return;  // the blocks left are skipped; the caller throws
    auto& s = scratch.local();
    s.fast.normals = normals;
    s.direct.normals = normals;
    for (std::size_t k = range.begin(); k < range.end(); ++k) {
      const std::size_t i = order[k];
      const Vec3 q = queries.point(i);
      if (plans && (k - range.begin()) % kGroup == 0) {
        Vec3 lo = q, hi = q;
        for (std::size_t j = k; j < std::min(range.end(), k + kGroup); ++j) {
          lo = lo.cwiseMin(queries.point(order[j]));
          hi = hi.cwiseMax(queries.point(order[j]));
        }
        build_block_plan(*index, lo, hi, params.h, s.plan);
      }
      if (!fast || !project_fast(*index, q, unit ? &*unit : nullptr, params, s.fast, s.result, s.counters,
                                 plans ? &s.plan : nullptr))
        s.result = unit ? project_dp_direct(points, q, *unit, params, s.direct)
                        : project_lsp_direct(points, q, params, s.direct);
      take(i, s.result);
    }
    const std::size_t now_done = done.fetch_add(range.size()) + range.size();
    if (options.progress) {
      std::unique_lock lock(progress_mutex, std::try_to_lock);
      const auto now = std::chrono::steady_clock::now();
      if (lock.owns_lock() && now - last_report > std::chrono::milliseconds(500) && now_done < n) {
        last_report = now;
        options.progress(now_done, n);
      }
    }
  };

  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, block), body, tbb::simple_partitioner());
  });
  if (options.cancelled()) throw Cancelled();
  if (options.progress) options.progress(n, n);
  if (counters)
    for (const auto& s : scratch) counters->add(s.counters);
}

void RunStats::add(const Projection& r) {
  ++stops[static_cast<std::size_t>(r.stop)];
  ++surfaces[static_cast<std::size_t>(r.surface)];
  iterations_total += r.iterations;
  support_total += r.support;
}

void RunStats::add(const RunStats& o) {
  for (std::size_t k = 0; k < stops.size(); ++k) stops[k] += o.stops[k];
  for (std::size_t k = 0; k < surfaces.size(); ++k) surfaces[k] += o.surfaces[k];
  iterations_total += o.iterations_total;
  support_total += o.support_total;
}

RunStats summarize(const std::vector<Projection>& results) {
  RunStats s;
  for (const auto& r : results) s.add(r);
  return s;
}

}  // namespace lsproj
