// Throughput of the direct evaluation (the oracle; spec §6: O(N) per query): thinning queries on
// generated noisy spheres, with the defaults and the paper preset, on 1 thread and on all threads.
// Prints a table and writes perf/throughput.json (or the path given as the first argument).
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"

#include "perf/record.hpp"

#include <tbb/info.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

using namespace lsproj;

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "throughput.json";
  const int all = tbb::info::default_concurrency();
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("direct evaluation, thinning queries (a subsample of the cloud's own points)\n");
  std::printf("%9s %8s %-8s %8s %14s %14s %7s\n", "N", "queries", "preset", "iters", "1 thread q/s",
              "all q/s", "ratio");
  for (std::size_t n : {10000u, 30000u, 100000u, 300000u}) {
    const Cloud cloud = noisy_sphere(n, 1.0, 0.01, 1);
    const std::size_t q = std::min<std::size_t>(n, 3e8 / n);  // about 3e8 weight evaluations per run
    Cloud queries;
    for (std::size_t i = 0; i < q; ++i) {
      const std::size_t k = i * n / q;
      queries.push_point(cloud.x[k], cloud.y[k], cloud.z[k]);
    }
    const double spacing = estimate_spacing(cloud.view());
    for (const auto& [name, params] : {std::pair{"default", Params{}}, std::pair{"paper", Params::paper()}}) {
      const auto r = resolve(params, spacing);
      double qps[2];
      double iters = 0;
      for (int t = 0; t < 2; ++t) {
        RunOptions run;
        run.threads = t == 0 ? 1 : all;
        run.exact = true;
        const auto t0 = std::chrono::steady_clock::now();
        const auto res = project_queries(cloud.view(), queries.view(), r, std::nullopt, run);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        qps[t] = static_cast<double>(q) / s;
        iters = static_cast<double>(summarize(res).iterations_total) / static_cast<double>(q);
      }
      std::printf("%9zu %8zu %-8s %8.2f %14.0f %14.0f %7.2f\n", n, q, name, iters, qps[0], qps[1],
                  qps[1] / qps[0]);
      std::fflush(stdout);
      rows.push_back({{"n", n},
                      {"queries", q},
                      {"preset", name},
                      {"mean_iterations", iters},
                      {"qps_1_thread", qps[0]},
                      {"qps_all_threads", qps[1]},
                      {"threads", all},
                      {"ratio", qps[1] / qps[0]}});
    }
  }
  perf::write_record(out, "throughput", argc, argv, rows);
  std::printf("written: %s\n", out.c_str());
  return 0;
}
