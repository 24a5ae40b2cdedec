// lsproj thinning next to the peers a PCL or CGAL user would reach for, on the same generated
// scans in the same run: throughput and mean distance to the true surface after smoothing.
// CGAL jet_smooth_point_set is built when libcgal-dev is installed, PCL MovingLeastSquares
// (order 2, search radius 3 and 6 x spacing: about 28 and 113 neighbours) with -DLSPROJ_WITH_PCL=ON
// (scripts/peers.sh installs both). Usage: peers [max_n=1000000] [json=peers.json]
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/thin.hpp"
#include "peer_smoothing.hpp"
#include "scans.hpp"

#include "perf/record.hpp"

#include <tbb/info.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>

using namespace lsproj;
using Clock = std::chrono::steady_clock;

namespace {

double mean_distance(const std::vector<Vec3>& pts) {
  double sum = 0;
  for (const Vec3& p : pts) sum += perf::benchmark_distance(p);
  return sum / static_cast<double>(pts.size());
}

double mean_distance(const Cloud& c) {
  std::vector<Vec3> pts(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) pts[i] = c.point(i);
  return mean_distance(pts);
}

struct Row {
  std::string method;
  double seconds, distance;
};

#if LSPROJ_HAVE_CGAL
Row cgal_jet(const Cloud& cloud, unsigned k) {
  const perf::Smoothed s = perf::cgal_jet_smooth(cloud, k);
  return {"CGAL jet_smooth_point_set k=" + std::to_string(k), s.seconds, mean_distance(s.points)};
}
#endif

#if LSPROJ_HAVE_PCL
Row pcl_mls(const Cloud& cloud, double radius) {
  const perf::Smoothed s = perf::pcl_mls_smooth(cloud, radius);
  char name[96];
  std::snprintf(name, sizeof name, "PCL MovingLeastSquares order 2 r=%.3g (%zu out)", radius,
                s.points.size());
  return {name, s.seconds, mean_distance(s.points)};
}
#endif

}  // namespace

int main(int argc, char** argv) {
  const std::size_t max_n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000000;
  const std::string json_path = argc > 2 ? argv[2] : "peers.json";
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("%9s %-36s %10s %12s %14s\n", "N", "method", "seconds", "points/s", "mean distance");
  for (std::size_t n = 100000; n <= max_n; n *= 10) {
    const Cloud cloud = perf::benchmark_scan(n);
    std::vector<Row> results{{"noisy input", 0.0, mean_distance(cloud)}};
    {
      Cloud thinned = cloud;
      const auto t0 = Clock::now();
      const auto prm = resolve(Params{}, estimate_spacing(thinned.view()));
      thin_in_place(thinned, prm, RunOptions{});
      results.push_back({"lsproj thin (defaults, fast path)",
                         std::chrono::duration<double>(Clock::now() - t0).count(), mean_distance(thinned)});
    }
#if LSPROJ_HAVE_CGAL
    results.push_back(cgal_jet(cloud, 24));
#else
    std::printf("%9zu %-36s (not built: libcgal-dev not installed)\n", n, "CGAL jet_smooth_point_set");
#endif
#if LSPROJ_HAVE_PCL
    for (double r : {3.0, 6.0}) results.push_back(pcl_mls(cloud, r * estimate_spacing(cloud.view())));
#else
    std::printf("%9zu %-36s (not built: configure with -DLSPROJ_WITH_PCL=ON, scripts/peers.sh)\n", n,
                "PCL MovingLeastSquares order 2");
#endif
    for (const auto& r : results) {
      const double pps = r.seconds > 0 ? static_cast<double>(n) / r.seconds : 0.0;
      std::printf("%9zu %-36s %10.3f %12.0f %14.4g\n", n, r.method.c_str(), r.seconds, pps, r.distance);
      rows.push_back({{"n", n},
                      {"method", r.method},
                      {"seconds", r.seconds},
                      {"points_per_second", pps},
                      {"mean_distance_mm", r.distance},
                      {"threads", tbb::info::default_concurrency()}});
    }
    std::fflush(stdout);
  }
  perf::write_record(json_path, "peers", argc, argv, rows);
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
