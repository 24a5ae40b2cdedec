// lsproj curve --cloud CLOUD --curve CURVE -o OUT.json: lsproj::curve_file (<lsproj/jobs.hpp>), a
// curve onto a cloud (spec §5.3) as a B-spline, densely sampled beside it.
#include "cli/command.hpp"

#include <cstdio>
#include <memory>

namespace lsproj::cli {

namespace {

struct CurveArgs {
  std::string cloud, curve, output;
  CurveFileOptions options;
  ProjectionArgs projection;
  RunArgs run;
};

int run_curve(const CurveArgs& a) {
  const Common c = common_from(a.projection, a.run);
  const auto r = report_of(curve_file(a.cloud, a.curve, a.output, c.params, a.options, c.job));
  if (!c.quiet)
    std::fprintf(stderr, "curve: %zu samples projected onto %zu points, B-spline with %zu control points\n",
                 a.options.samples, r["points"].get<std::size_t>(), r["control_points"].get<std::size_t>());
  return 0;
}

}  // namespace

Command add_curve(CLI::App& app) {
  auto a = std::make_shared<CurveArgs>();
  Command c;
  c.app = app.add_subcommand("curve", "Project a curve onto a cloud and fit a B-spline to it");
  c.app->add_option("--cloud", a->cloud, "the cloud projected onto")->type_name("CLOUD")->required();
  c.app
      ->add_option(
          "--curve", a->curve,
          "the curve: a polyline (any point format) or a B-spline (JSON: degree, knots, control_points)")
      ->type_name("CURVE.xyz|CURVE.json")
      ->required();
  c.app->add_option("-o,--output", a->output, "samples, projected and smoothed points, and the B-spline")
      ->type_name("OUT.json")
      ->required();
  c.app->add_option("--samples", a->options.samples, "points along the curve (default 200)")
      ->type_name("N")
      ->check(kCount);
  c.app
      ->add_option("--smooth", a->options.smoothing,
                   "lambda of the second-difference fairing of the projected points (default 1)")
      ->type_name("L")
      ->check(kFinite);
  c.app
      ->add_option("--xyz", a->options.sampled_output,
                   "the fitted B-spline sampled at 10 x N points (default: OUT with .xyz)")
      ->type_name("OUT.xyz");
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  c.run = [a] { return run_curve(*a); };
  return c;
}

}  // namespace lsproj::cli
