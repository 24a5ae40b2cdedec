// The paper's Table 1 (spec §5): a bicubic B-spline surface, clouds of N random samples of it, 20
// test points on a curve above it, ground truth by Newton-Raphson orthogonal projection onto the
// surface. Columns: N, passes, final sub-cloud, seconds for the 20 queries (direct and fast), and the
// relative error (1/l) sum |q'_i - q^S_i| / |q_i - q^S_i|. Usage: table1 [json=table1.json]
#include "bspline_surface.hpp"
#include "engine/auto_params.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"

#include "perf/record.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

using namespace lsproj;

int main(int argc, char** argv) {
  const std::string json_path = argc > 1 ? argv[1] : "table1.json";
  const perf::BSplineSurface surface;
  std::vector<Vec3> feet;
  const Cloud queries = perf::test_points(surface, feet);
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("Table 1: bicubic B-spline surface over 10 x 10 units, 20 test points 0.5 above it\n");
  std::printf("%8s %-8s %7s %8s %12s %12s %10s\n", "N", "preset", "passes", "sub-cloud", "direct s", "fast s",
              "rel. error");
  for (std::size_t n : {10000u, 30000u, 60000u, 100000u, 200000u, 300000u}) {
    Random rng(n);
    Cloud cloud;
    cloud.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 p = surface.at(rng.uniform(), rng.uniform());
      cloud.push_point(p.x(), p.y(), p.z());
    }
    const SpatialIndex index = build_index(cloud.view(), RunOptions{});
    for (const auto& [preset, params] :
         {std::pair{"paper", Params::paper()}, std::pair{"default", Params{}}}) {
      const auto prm = resolve(params, cloud.view(), index, RunOptions{});
      RunOptions exact;
      exact.exact = true;
      exact.threads = 1;
      RunOptions fast;
      fast.threads = 1;
      auto t0 = std::chrono::steady_clock::now();
      const auto a = project_queries(cloud.view(), queries.view(), prm, std::nullopt, exact);
      const double direct_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      t0 = std::chrono::steady_clock::now();
      const auto b = project_queries(cloud.view(), queries.view(), prm, std::nullopt, fast);
      const double fast_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      double passes = 0, support = 0, error = 0;
      bool same = true;
      for (std::size_t k = 0; k < a.size(); ++k) {
        passes += a[k].iterations;
        support += static_cast<double>(a[k].support);
        error += (a[k].point - feet[k]).norm() / (queries.point(k) - feet[k]).norm();
        same = same && a[k].iterations == b[k].iterations && a[k].support == b[k].support;
      }
      const double l = static_cast<double>(a.size());
      std::printf("%8zu %-8s %7.2f %8.1f %12.4f %12.4f %10.3e%s\n", n, preset, passes / l, support / l,
                  direct_s, fast_s, error / l, same ? "" : "  (fast path differs!)");
      std::fflush(stdout);
      rows.push_back({{"n", n},
                      {"preset", preset},
                      {"h", prm.h},
                      {"min_support", prm.min_support},
                      {"fit", name_of(prm.fit)},
                      {"mean_passes", passes / l},
                      {"mean_sub_cloud", support / l},
                      {"direct_seconds", direct_s},
                      {"fast_seconds", fast_s},
                      {"relative_error", error / l},
                      {"fast_equals_direct", same}});
    }
  }
  perf::write_record(json_path, "table1", argc, argv, rows);
  std::printf("times on 1 thread; the paper: 0.48 s for 20 queries on 300,000 points (Pentium IV 1.7 GHz)\n");
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
