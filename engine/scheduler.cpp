#include "engine/scheduler.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <mutex>

namespace lsproj {

std::vector<Projection> project_queries(const CloudView& cloud, const CloudView& queries,
                                        const ResolvedParams& params,
                                        const std::optional<Vec3>& direction, const RunOptions& options) {
  const std::size_t n = queries.size();
  std::vector<Projection> results(n);
  if (n == 0) return results;

  tbb::enumerable_thread_specific<DirectScratch> scratch;
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  auto last_report = std::chrono::steady_clock::now();
  const std::size_t block = std::max<std::size_t>(1, options.block_size);

  auto body = [&](const tbb::blocked_range<std::size_t>& range) {
    auto& s = scratch.local();
    for (std::size_t i = range.begin(); i < range.end(); ++i) {
      const Vec3 q = queries.point(i);
      results[i] = direction ? project_dp_direct(cloud, q, *direction, params, s)
                             : project_lsp_direct(cloud, q, params, s);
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

  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, block), body, tbb::simple_partitioner());
  });
  if (options.progress) options.progress(n, n);
  return results;
}

RunStats summarize(const std::vector<Projection>& results) {
  RunStats s;
  for (const auto& r : results) {
    ++s.stops[static_cast<std::size_t>(r.stop)];
    s.iterations_total += r.iterations;
    s.support_total += r.support;
  }
  return s;
}

}  // namespace lsproj
