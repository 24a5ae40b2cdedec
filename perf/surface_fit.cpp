// Surface fitting (docs/surface.md) on noisy samples of analytic patches: the whole surface job
// (read, index, DBS, parameterization, least squares, write) timed as the CLI runs it, and the
// fitted surface against the true one. Noise sigma = 0.2 % of the patch's diagonal, along the normal.
//   perf/surface_fit [COUNTS] [OUT.json] [NOISES]
// COUNTS: points inside the boundary (default 100000,1000000); NOISES: sigma as fractions of the
// diagonal (default 0.002, the issue's; more are run at the first count only).
#include "args.hpp"
#include "record.hpp"

#include <lsproj/io.hpp>
#include <lsproj/jobs.hpp>
#include "io/bspline.hpp"
#include "ops/synthetic.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace lsproj;

namespace {

constexpr double kMargin = 0.04;  // the cloud extends this far beyond the boundary, in (s, t)

struct Shape {
  const char* name;
  PatchShape shape;
};

double patch_diagonal(PatchShape shape) {
  Bounds b;
  std::vector<Vec3> grid;
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 100; ++j) grid.push_back(patch_point(shape, i / 100.0, j / 100.0));
  return cloud_of(grid).bounds().diagonal();
}

// RMS distance to the true surface over a 101 x 101 grid of the fitted patch's domain.
double true_rms(PatchShape shape, const BSplineSurface& s) {
  double sum = 0;
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 100; ++j) {
      const double d = distance_to_patch(shape, s.at(i / 100.0, j / 100.0));
      sum += d * d;
    }
  return std::sqrt(sum / (101.0 * 101.0));
}

}  // namespace

int main(int argc, char** argv) {
  const auto counts = perf::counts_of(argc > 1 ? argv[1] : "100000,1000000");
  const std::string out = argc > 2 ? argv[2] : "perf/results/surface_fit.json";
  const std::vector<double> noises = perf::numbers_of(argc > 3 ? argv[3] : "0.002");
  const std::string dir = (std::filesystem::temp_directory_path() / "lsproj-surface-fit").string();
  std::filesystem::create_directories(dir);
  const Shape shapes[] = {{"folded cylinder", PatchShape::folded_cylinder},
                          {"sphere cap", PatchShape::sphere_cap},
                          {"torus", PatchShape::torus},
                          {"wave", PatchShape::wave},
                          {"bowl", PatchShape::bowl},
                          {"saddle", PatchShape::saddle},
                          {"helicoid", PatchShape::helicoid},
                          {"cone", PatchShape::cone}};
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("%-16s %9s %9s %7s %8s %8s %6s %5s %8s\n", "shape", "inside", "used", "net", "rms/sig",
              "true/sig", "folds", "dbs", "seconds");
  for (const double noise : noises)
    for (const std::size_t inside : counts)
      for (const Shape& sh : shapes) {
        if (noise != noises.front() && inside != counts.front()) continue;
        const double sigma = noise * patch_diagonal(sh.shape);
        const auto total = static_cast<std::size_t>(
            std::lround(static_cast<double>(inside) * (1 + 2 * kMargin) * (1 + 2 * kMargin)));
        const std::string cloud = dir + "/cloud.ply", outline = dir + "/outline.xyz",
                          patch = dir + "/patch.json", report = dir + "/report.json";
        write(cloud, noisy_patch(sh.shape, total, sigma, kMargin, 42));
        write(outline, cloud_of(patch_outline(sh.shape, 100)));
        JobOptions job;
        job.report = report;
        const auto t0 = std::chrono::steady_clock::now();
        surface_file(cloud, outline, patch, {}, {}, job);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const auto rep = nlohmann::json::parse(std::ifstream(report));
        const auto& s = rep["surface"];
        const BSplineSurface fitted = io::read_surface(patch);
        const double t_rms = true_rms(sh.shape, fitted);
        std::printf("%-16s %6.4f %9zu %9zu %3zux%-3zu %8.3f %8.3f %6zu %5d %8.2f\n", sh.name, noise, inside,
                    s["points_used"].get<std::size_t>(), fitted.count_u, fitted.count_v,
                    s["rms"].get<double>() / sigma, t_rms / sigma, s["fold_overs"].get<std::size_t>(),
                    s["iterations"].get<int>(), seconds);
        std::fflush(stdout);
        rows.push_back({{"shape", sh.name},
                        {"points_inside_target", inside},
                        {"points", total},
                        {"noise_over_diagonal", noise},
                        {"sigma", sigma},
                        {"points_used", s["points_used"]},
                        {"points_outside", s["points_outside"]},
                        {"points_far", s["points_far"]},
                        {"control_u", fitted.count_u},
                        {"control_v", fitted.count_v},
                        {"cloud_to_surface_rms_over_sigma", s["rms"].get<double>() / sigma},
                        {"surface_to_true_rms_over_sigma", t_rms / sigma},
                        {"fold_overs", s["fold_overs"]},
                        {"base_rounds", s["iterations"]},
                        {"base_converged", s["converged"]},
                        {"seconds", seconds},
                        {"stages", rep["seconds"]},
                        {"phases", s["seconds"]},
                        {"trials", s["trials"]}});
      }
  perf::write_record(out, "surface_fit", argc, argv, rows);
  std::printf("wrote %s\n", out.c_str());
}
