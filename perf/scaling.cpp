// Whole thinning jobs as N grows: a noisy unit sphere of N points (noise sigma = k mean spacings,
// mean spacing sqrt(4 pi / N)), thinned with the defaults as `lsproj thin` does (spacing estimate,
// index, fast path; no file I/O), on all threads. Prints seconds and points/s per job, the queries
// that needed an exact pass 1 or took the min-support set of the m heaviest points, the error
// before and after, and per noise level the exponent b of a least-squares fit time ~ N^b.
// Usage: scaling [json=scaling.json] [sizes=1000000,4000000,20000000] [noise=1,2,4]
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin.hpp"

#include "record.hpp"

#include <tbb/info.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

using namespace lsproj;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::vector<double> numbers(const std::string& list) {
  std::vector<double> v;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, ',');) v.push_back(std::stod(item));
  return v;
}

double mean_distance(const Cloud& c) {
  double sum = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) sum += distance_to_sphere(c.point(i), 1.0);
  return sum / static_cast<double>(c.size());
}

// Slope of the least-squares line through (log x, log y).
double fitted_exponent(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string json_path = argc > 1 ? argv[1] : "scaling.json";
  const auto sizes = numbers(argc > 2 ? argv[2] : "1000000,4000000,20000000");
  const auto noise = numbers(argc > 3 ? argv[3] : "1,2,4");
  const int threads = tbb::info::default_concurrency();
  nlohmann::ordered_json record = perf::record_head("scaling", argc, argv);
  record["threads"] = threads;
  record["shape"] = "unit sphere";
  record["jobs"] = nlohmann::json::array();
  std::printf(
      "| N | noise (spacings) | seconds | points/s | exact pass 1 | m heaviest | fallbacks | error before | "
      "error after |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (const double k : noise) {
    std::vector<double> ns, times;
    for (const double nd : sizes) {
      const auto n = static_cast<std::size_t>(nd);
      const double sigma = k * std::sqrt(4 * std::numbers::pi / nd);
      Cloud cloud = noisy_sphere(n, 1.0, sigma, 1234);
      const double before = mean_distance(cloud);
      RunOptions run;
      run.threads = threads;
      const auto t0 = Clock::now();
      const auto prm = resolve(Params{}, estimate_spacing(cloud.view()));
      const SpatialIndex index = build_index(cloud.view(), run);
      FastCounters counters;
      thin_in_place(cloud, prm, run, &index, &counters);
      const double seconds = seconds_since(t0);
      const double after = mean_distance(cloud);
      ns.push_back(nd);
      times.push_back(seconds);
      std::printf("| %zu | %g | %.2f | %.0f | %zu | %zu | %zu | %.3e | %.3e |\n", n, k, seconds, nd / seconds,
                  counters.tightened, counters.heaviest, counters.fallbacks, before, after);
      std::fflush(stdout);
      record["jobs"].push_back({{"n", n},
                                {"noise_spacings", k},
                                {"sigma", sigma},
                                {"h", prm.h},
                                {"min_support", prm.min_support},
                                {"seconds", seconds},
                                {"points_per_second", nd / seconds},
                                {"exact_pass_one", counters.tightened},
                                {"min_support_heaviest", counters.heaviest},
                                {"fallbacks", counters.fallbacks},
                                {"direct_by_cost", counters.direct_by_cost},
                                {"error_before", before},
                                {"error_after", after}});
    }
    const double b = fitted_exponent(ns, times);
    std::printf("noise %g spacings: time ~ N^%.3f\n", k, b);
    record["exponents"][std::to_string(k)] = b;
  }
  std::ofstream(json_path) << record.dump(2) << "\n";
  return 0;
}
