// lsproj demo: the main job on a generated default: a noisy scan of a sphere (or a wave), thinned
// through the same file path as `lsproj thin`, with the error to the true surface before and after.
#include "cli/command.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/synthetic.hpp"

#include <lsproj/errors.hpp>
#include <lsproj/io.hpp>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>

namespace lsproj::cli {

namespace {

// A generated surface of the demo: its scan and its exact distance function.
struct DemoSurface {
  std::string name;
  std::function<Cloud(std::size_t, double, std::uint64_t)> scan;
  std::function<double(const Vec3&)> distance;
  std::string description;
};

DemoSurface demo_surface(const std::string& name) {
  if (name == "sphere")
    return {name,
            [](std::size_t n, double sigma, std::uint64_t seed) { return noisy_sphere(n, 1.0, sigma, seed); },
            [](const Vec3& p) { return distance_to_sphere(p, 1.0); }, "sphere of radius 1"};
  if (name == "wave")
    return {name,
            [](std::size_t n, double sigma, std::uint64_t seed) { return noisy_wave(n, 0.1, sigma, seed); },
            [](const Vec3& p) { return distance_to_wave(p, 0.1); },
            "height field z = 0.1 sin 2pi x sin 2pi y on the unit square"};
  throw UsageError("unknown --surface '" + name + "' (known: sphere, wave)");
}

double mean_distance(const Cloud& c, const DemoSurface& surface) {
  double sum = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) sum += surface.distance(c.point(i));
  return c.empty() ? 0.0 : sum / static_cast<double>(c.size());
}

struct DemoArgs {
  std::string surface = "sphere", output = "lsproj-demo";
  std::size_t points = 20000;
  double noise = 0.01;
  std::uint64_t seed = 1;
  ProjectionArgs projection;
  RunArgs run;
};

int run_demo(const DemoArgs& a) {
  const Common c = common_from(a.projection, a.run);
  const std::size_t n = a.points;
  const double sigma = a.noise;
  const DemoSurface surface = demo_surface(a.surface);
  if (n < 2) throw UsageError("--points must be at least 2");
  const std::string& dir = a.output;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir, "cannot create directory: " + ec.message());
  const std::string scan = dir + "/scan.ply", thinned = dir + "/thinned.ply";
  const std::string report_path = c.job.report.empty() ? dir + "/report.json" : c.job.report;
  const JobContext job(c.job);
  JobRecord report("demo", report_path);
  StageTimer timer;

  const Cloud generated = surface.scan(n, sigma, a.seed);
  lsproj::write(scan, generated);
  thin_job(scan, thinned, c.params, job, report, timer);
  const Cloud result = lsproj::read(thinned).cloud;
  const double before = mean_distance(generated, surface), after = mean_distance(result, surface);
  report["demo"] = {{"surface", surface.name},
                    {"noise_sigma", sigma},
                    {"mean_distance_before", before},
                    {"mean_distance_after", after}};
  report.finish(timer);
  const auto& p = report.doc()["projection"];
  std::printf("demo: %s, %zu points, Gaussian noise sigma %g along the normals\n",
              surface.description.c_str(), n, sigma);
  std::printf("mean distance to the true surface: before %.6g, after %.6g (%.2fx closer)\n", before, after,
              after > 0 ? before / after : 0.0);
  std::printf("thinned %zu points in %.3f s: %.0f points/s on %d threads (h = %.4g, min-support %zu)\n", n,
              timer["project"], p["queries_per_second"].get<double>(), job.threads(),
              report.doc()["params"]["h"].get<double>(),
              report.doc()["params"]["min_support"].get<std::size_t>());
  std::printf("files: %s, %s, %s\n", scan.c_str(), thinned.c_str(), report_path.c_str());
  return 0;
}

}  // namespace

Command add_demo(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  Command c;
  c.app =
      app.add_subcommand("demo", "Generate a noisy scan of a known surface, thin it, and print the error");
  c.app
      ->add_option("--surface", a->surface,
                   "sphere: radius 1 (default); wave: z = 0.1 sin 2pi x sin 2pi y on the unit square")
      ->type_name("sphere|wave");
  c.app->add_option("--points", a->points, "points of the scan (default 20000)")
      ->type_name("N")
      ->check(kCount);
  c.app->add_option("--noise", a->noise, "Gaussian noise along the normals, in surface units (default 0.01)")
      ->type_name("SIGMA")
      ->check(kFinite);
  c.app->add_option("--seed", a->seed, "seed of the generated scan (default 1)")
      ->type_name("S")
      ->check(kCount);
  c.app
      ->add_option("-o,--output,--out", a->output,
                   "where scan.ply, thinned.ply and report.json go (default lsproj-demo)")
      ->type_name("DIR");
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  c.run = [a] { return run_demo(*a); };
  return c;
}

}  // namespace lsproj::cli
