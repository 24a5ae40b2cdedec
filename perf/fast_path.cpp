// Throughput of the certified fast path against the direct evaluation and against the gather floor
// (a radius search that only collects each query's candidate pass-2 ball), on generated noisy scans
// of a known surface, for thinning queries (cloud points) and off-cloud queries, 1 thread and all.
// Usage: fast_path [max_n=1000000] [queries=20000] [json=fast_path.json] [min_n=10000]
// [presets=default,paper]
#include "engine/kdtree.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "kernels/weights.hpp"
#include "ops/synthetic.hpp"
#include "scans.hpp"

#include "perf/record.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

using namespace lsproj;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The queries of a thinning job as its Morton-ordered blocks see them: the cloud points in a square
// window of the scan (away from its edges) holding about n points, optionally lifted along z.
Cloud window(const Cloud& c, std::size_t n, double lift) {
  const double side =
      1000.0 * std::sqrt(std::min(1.0, static_cast<double>(n) / static_cast<double>(c.size())));
  const double x0 = 300.0, y0 = 200.0;  // mm: inside the 1000 x 1000 mm scan when side <= 700 mm
  Cloud q;
  for (std::size_t k = 0; k < c.size() && q.size() < n; ++k)
    if (c.x[k] >= x0 && c.x[k] < x0 + side && c.y[k] >= y0 && c.y[k] < y0 + side)
      q.push_point(c.x[k], c.y[k], c.z[k] + lift);
  return q;
}

// The gather floor: for each query, the ball the fast path gathers (every point that can be in S2,
// radius from the nearest distance as in engine/fast_path/fast_lsp.cpp), collected by nanoflann, nothing
// else.
double gather_floor_qps(const Cloud& cloud, const Cloud& queries, const EngineParams& prm, int threads,
                        double* mean_ball) {
  const CloudTree nearest(cloud.view(), 32);
  const KdTree& tree = nearest.tree;
  tbb::enumerable_thread_specific<std::vector<std::pair<std::size_t, double>>> found;
  std::atomic<std::size_t> total{0};
  tbb::task_arena arena(threads);
  const auto t0 = Clock::now();
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, queries.size(), [&](std::size_t i) {
      const double q[3] = {queries.x[i], queries.y[i], queries.z[i]};
      std::size_t idx;
      double d2_min;
      tree.knnSearch(q, 1, &idx, &d2_min);
      const double r2 = gathered_ball_squared_radius(d2_min, kernels::weight_scale(d2_min, prm.h));
      auto& f = found.local();
      total += tree.radiusSearch(q, r2, f, nanoflann::SearchParams(32, 0, false));
    });
  });
  const double s = seconds_since(t0);
  *mean_ball = static_cast<double>(total) / static_cast<double>(queries.size());
  return static_cast<double>(queries.size()) / s;
}

struct Run {
  double qps = 0;
  FastCounters counters;
};

Run run(const Cloud& cloud, const Cloud& queries, const EngineParams& prm, bool exact, int threads,
        const SpatialIndex* index) {
  RunOptions o;
  o.threads = threads;
  o.exact = exact;
  Run r;
  const auto t0 = Clock::now();
  project_queries(cloud.view(), queries.view(), prm, std::nullopt, o, index, &r.counters);
  r.qps = static_cast<double>(queries.size()) / seconds_since(t0);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t max_n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000000;
  const std::size_t n_queries = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 20000;
  const std::string json_path = argc > 3 ? argv[3] : "fast_path.json";
  const std::size_t min_n = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 10000;
  const std::string presets = argc > 5 ? argv[5] : "default,paper";
  const int all = tbb::info::default_concurrency();
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf(
      "surface: z = 100 sin(2 pi x/1000) sin(2 pi y/1000) mm over 1000 x 1000 mm, noise sigma = 0.4 x "
      "spacing along the normal\n");
  std::printf("%9s %-8s %-6s %7s %9s %9s %9s %8s %8s %9s %7s %8s %6s\n", "N", "preset", "query", "h",
              "fast 1t", "fast all", "direct", "fast/dir", "2t/1t", "floor", "/floor", "fallback", "exact1");
  for (std::size_t n = min_n; n <= max_n; n *= 10) {
    const Cloud cloud = perf::benchmark_scan(n);
    const double spacing = estimate_spacing(cloud.view());
    auto t0 = Clock::now();
    const SpatialIndex index = build_index(cloud.view(), RunOptions{});
    const double index_s = seconds_since(t0);
    for (const auto& [preset, params] :
         {std::pair{"default", Params{}}, std::pair{"paper", Params::paper()}}) {
      if (presets.find(preset) == std::string::npos) continue;
      const auto prm = resolve(params, spacing);
      for (const char* kind : {"thin", "off"}) {
        const double lift = std::string(kind) == "off" ? 2.0 * prm.h : 0.0;
        const Cloud queries = window(cloud, n_queries, lift);
        const Cloud direct_queries =
            window(cloud, std::max<std::size_t>(20, std::min<std::size_t>(n_queries, 2e8 / n)), lift);
        // The shared machine's noise: 1 thread and all threads alternate 3 times, the best of each counts.
        Run f1, fa;
        for (int rep = 0; rep < 3; ++rep) {
          const Run one = run(cloud, queries, prm, false, 1, &index),
                    every = run(cloud, queries, prm, false, all, &index);
          if (one.qps > f1.qps) f1 = one;
          if (every.qps > fa.qps) fa = every;
        }
        const Run d = run(cloud, direct_queries, prm, true, all, nullptr);
        double ball = 0;
        double floor = 0;  // best of 3 as well, like the fast path's runs
        for (int rep = 0; rep < 3; ++rep)
          floor = std::max(floor, gather_floor_qps(cloud, queries, prm, all, &ball));
        const double fb = static_cast<double>(fa.counters.fallbacks) / static_cast<double>(queries.size());
        const double ex = static_cast<double>(fa.counters.tightened) / static_cast<double>(queries.size());
        std::printf("%9zu %-8s %-6s %7.3g %9.0f %9.0f %9.0f %8.1f %8.2f %9.0f %7.3f %8.4f %6.3f\n", n, preset,
                    kind, prm.h, f1.qps, fa.qps, d.qps, fa.qps / d.qps, fa.qps / f1.qps, floor,
                    fa.qps / floor, fb, ex);
        std::fflush(stdout);
        rows.push_back(
            {{"n", n},
             {"preset", preset},
             {"queries", kind},
             {"h", prm.h},
             {"index_seconds", index_s},
             {"fast_qps_1_thread", f1.qps},
             {"fast_qps_all_threads", fa.qps},
             {"threads", all},
             {"direct_qps_all_threads", d.qps},
             {"direct_queries", direct_queries.size()},
             {"fast_over_direct", fa.qps / d.qps},
             {"threads_scaling", fa.qps / f1.qps},
             {"gather_floor_qps", floor},
             {"gather_floor_mean_ball", ball},
             {"fraction_of_floor", fa.qps / floor},
             {"fallback_rate", fb},
             {"exact_pass_one_rate", ex},
             {"mean_leaves_weighed", static_cast<double>(fa.counters.leaves_weighed) / queries.size()},
             {"mean_nodes_bounded", static_cast<double>(fa.counters.nodes_bounded) / queries.size()},
             {"expansion_rate", static_cast<double>(fa.counters.expansions) / queries.size()}});
      }
    }
  }
  perf::write_record(json_path, "fast_path", argc, argv, rows);
  std::printf("peers (PCL, CGAL) on the same scans: perf/peers\n");
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
