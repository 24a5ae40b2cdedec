// Chooses the default scale factor (h = f x spacing) and min-support m: thins generated noisy scans
// of known surfaces with each pair and prints the mean distance to the true surface after thinning,
// relative to before. Usage: defaults_sweep [points=20000] [json=defaults_sweep.json].
#include "engine/params.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin.hpp"

#include "perf/record.hpp"

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

using namespace lsproj;

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 20000;
  const std::string json_path = argc > 2 ? argv[2] : "defaults_sweep.json";
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  struct Case {
    std::string name;
    Cloud cloud;
    std::function<double(const Vec3&)> distance;
  };
  std::vector<Case> cases;
  for (double sigma : {0.005, 0.01, 0.02})
    cases.push_back({"sphere r=1 sigma=" + std::to_string(sigma).substr(0, 5), noisy_sphere(n, 1.0, sigma, 1),
                     [](const Vec3& p) { return distance_to_sphere(p, 1.0); }});
  for (double sigma : {0.0025, 0.005})
    cases.push_back({"wave a=0.1 sigma=" + std::to_string(sigma).substr(0, 6), noisy_wave(n, 0.1, sigma, 2),
                     [](const Vec3& p) { return distance_to_wave(p, 0.1); }});
  const double factors[] = {2, 3, 4, 6, 8};
  const std::size_t supports[] = {8, 16, 24, 32, 48};
  std::vector<std::vector<double>> worst(std::size(factors), std::vector<double>(std::size(supports), 0.0));
  std::printf(
      "defaults sweep: %zu points per cloud; cell = mean distance to the true surface after / before "
      "thinning\n",
      n);
  for (const auto& c : cases) {
    double before = 0;
    for (std::size_t i = 0; i < c.cloud.size(); ++i) before += c.distance(c.cloud.point(i));
    before /= static_cast<double>(c.cloud.size());
    const double spacing = estimate_spacing(c.cloud.view());
    std::printf("\n%s (mean distance before %.5g, spacing %.4g)\n   f \\ m", c.name.c_str(), before, spacing);
    for (auto m : supports) std::printf("  %6zu", m);
    std::printf("\n");
    for (std::size_t fi = 0; fi < std::size(factors); ++fi) {
      const double f = factors[fi];
      std::printf("  %5.1f", f);
      for (std::size_t mi = 0; mi < std::size(supports); ++mi) {
        const std::size_t m = supports[mi];
        Params p;
        p.scale_factor = f;
        p.min_support = m;
        Cloud thinned = c.cloud;
        thin_in_place(thinned, resolve(p, spacing), RunOptions{});
        double after = 0;
        for (std::size_t i = 0; i < thinned.size(); ++i) after += c.distance(thinned.point(i));
        const double ratio = after / static_cast<double>(thinned.size()) / before;
        worst[fi][mi] = std::max(worst[fi][mi], ratio);
        rows.push_back({{"scan", c.name}, {"scale_factor", f}, {"min_support", m}, {"error_ratio", ratio}});
        std::printf("  %6.3f", ratio);
      }
      std::printf("\n");
      std::fflush(stdout);
    }
  }
  std::printf("\nworst case over the %zu scans\n   f \\ m", cases.size());
  for (auto m : supports) std::printf("  %6zu", m);
  std::printf("\n");
  for (std::size_t fi = 0; fi < std::size(factors); ++fi) {
    std::printf("  %5.1f", factors[fi]);
    for (double w : worst[fi]) std::printf("  %6.3f", w);
    std::printf("\n");
  }
  perf::write_record(json_path, "defaults_sweep", argc, argv, rows);
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
