// lsproj surface --cloud CLOUD --boundary OUTLINE -o PATCH.json: lsproj::surface_file
// (<lsproj/jobs.hpp>), a scan region fitted with a B-spline surface for CAD (docs/surface.md).
#include "cli/command.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

namespace lsproj::cli {

namespace {

struct SurfaceArgs {
  std::string cloud, boundary, output;
  std::optional<std::string> corners, control;
  SurfaceFileOptions options;
  ProjectionArgs projection;
  RunArgs run;
};

// A comma-separated list of counts (non-negative integers); how many is the job's to check (the
// boundary's corners are input: 3 corners is a bad boundary, exit 3).
std::vector<std::size_t> counts_of(const std::optional<std::string>& text, const std::string& option,
                                   const char* form) {
  std::vector<std::size_t> out;
  std::stringstream ss(*text);
  std::string part;
  while (std::getline(ss, part, ',')) {
    const auto x = parse_number(part);
    if (!x || !(*x >= 0) || *x != std::floor(*x) || *x > 1e12)
      throw UsageError(option + " expects " + form + " as non-negative integers");
    out.push_back(static_cast<std::size_t>(*x));
  }
  return out;
}

int run_surface(const SurfaceArgs& a) {
  const Common c = common_from(a.projection, a.run);
  SurfaceFileOptions o = a.options;
  if (a.corners) o.surface.corners = counts_of(a.corners, "--corners", "I,J,K,L");
  if (a.control) {
    const auto n = counts_of(a.control, "--control", "U,V");
    if (n.size() != 2) throw UsageError("--control expects U,V");
    o.surface.control_u = n[0];
    o.surface.control_v = n[1];
  }
  const auto r = report_of(surface_file(a.cloud, a.boundary, a.output, c.params, o, c.job));
  if (!c.quiet) {
    const auto& s = r["surface"];
    std::fprintf(
        stderr,
        "surface: %zu x %zu control points on %zu points (%zu outside, %zu far), rms %.4g, max %.4g, "
        "%d base rounds, %zu fold-overs\n",
        s["control_u"].get<std::size_t>(), s["control_v"].get<std::size_t>(),
        s["points_used"].get<std::size_t>(), s["points_outside"].get<std::size_t>(),
        s["points_far"].get<std::size_t>(), s["rms"].get<double>(), s["max"].get<double>(),
        s["iterations"].get<int>(), s["fold_overs"].get<std::size_t>());
  }
  return 0;
}

}  // namespace

Command add_surface(CLI::App& app) {
  auto a = std::make_shared<SurfaceArgs>();
  SurfaceFileOptions& o = a->options;
  Command c;
  c.app = app.add_subcommand("surface",
                             "Fit a B-spline surface to the region of a cloud inside a boundary (CAD)");
  c.app->add_option("--cloud", a->cloud, "the scan")->type_name("CLOUD")->required();
  c.app
      ->add_option(
          "--boundary", a->boundary,
          "a closed polyline on or near the cloud, topologically a rectangle (any point format, in order)")
      ->type_name("OUTLINE")
      ->required();
  c.app
      ->add_option("--corners", a->corners,
                   "indices of the boundary's four corners, in its order (default: the four sharpest turns)")
      ->type_name("I,J,K,L");
  c.app
      ->add_option("-o,--output", a->output,
                   "the surface (degree_u, degree_v, knots_u, knots_v, control_points) and its fit report")
      ->type_name("PATCH.json")
      ->required();
  c.app->add_option("--step", o.step, "the surface as STEP AP214 (B_SPLINE_SURFACE_WITH_KNOTS)")
      ->type_name("PATCH.step");
  c.app->add_option("--iges", o.iges, "the surface as IGES entity 128")->type_name("PATCH.igs");
  c.app->add_option("--mesh", o.mesh, "a triangulated evaluation of the surface, for viewing")
      ->type_name("MESH.ply");
  c.app->add_option("--points", o.points, "each cloud point used, with its u, v and distance")
      ->type_name("POINTS.ply");
  c.app->add_option("--degree", o.surface.degree, "degree in u and v (default 3)")
      ->type_name("P")
      ->check(kPositive);
  c.app
      ->add_option("--control", a->control,
                   "control points per direction (default: chosen by generalized cross-validation)")
      ->type_name("U,V");
  c.app
      ->add_option("--smoothing", o.surface.smoothing,
                   "lambda of the thin-plate fairing, relative to the data (default 1e-4)")
      ->type_name("L")
      ->check(kFinite);
  c.app
      ->add_option("--max-distance", o.surface.max_distance,
                   "points farther from the base surface are dropped (default 3 h)")
      ->type_name("D")
      ->check(kFinite);
  c.app
      ->add_option("--corrections", o.surface.corrections,
                   "the most parameter corrections of the final fit, each cutting the squared distances by "
                   "0.1 % (default 3)")
      ->type_name("N")
      ->check(kCount);
  c.app
      ->add_option("--mesh-resolution", o.mesh_resolution,
                   "quads per side of the mesh (default 8 per knot span, at least 64)")
      ->type_name("N")
      ->check(kCount);
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  c.run = [a] { return run_surface(*a); };
  return c;
}

}  // namespace lsproj::cli
