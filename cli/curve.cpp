// lsproj curve --cloud CLOUD --curve CURVE -o OUT.json: a curve onto a cloud (spec §5.3): sampled,
// LSP-projected, smoothed and interpolated by a B-spline; the B-spline densely sampled beside it.
#include "cli/command.hpp"

#include <cstdio>

namespace lsproj::cli {

std::size_t samples_of(const Args& a, std::size_t fallback) {
  const std::size_t n = count(a, "--samples", fallback);
  if (n < 4 || n > 10000000) throw UsageError("--samples expects an integer in [4, 10^7]");
  return n;
}

double smoothing_of(const Args& a) {
  const double l = number(a, "--smooth", 1.0);
  if (l < 0) throw UsageError("--smooth expects a number >= 0");
  return l;
}

namespace {

int run_curve(const Args& a) {
  const Common c = common_from(a);
  CurveFileOptions o;
  o.samples = samples_of(a, o.samples);
  o.smoothing = smoothing_of(a);
  o.sampled_output = value(a, "--xyz").value_or("");
  const auto r = report_of(
      curve_file(required(a, "--cloud"), required(a, "--curve"), required(a, "-o"), c.params, o, c.job));
  if (!c.quiet)
    std::fprintf(stderr, "curve: %zu samples projected onto %zu points, B-spline with %zu control points\n",
                 o.samples, r["points"].get<std::size_t>(), r["control_points"].get<std::size_t>());
  return 0;
}

}  // namespace

Command add_curve(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("curve", "Project a curve onto a cloud and fit a B-spline to it");
  value_option(c, "--cloud", "CLOUD", "the cloud projected onto")->required();
  value_option(c, "--curve", "CURVE.xyz|CURVE.json",
               "the curve: a polyline (any point format) or a B-spline (JSON: degree, knots, control_points)")
      ->required();
  value_option(c, "-o,--output", "OUT.json", "samples, projected and smoothed points, and the B-spline")
      ->required();
  value_option(c, "--samples", "N", "points along the curve (default 200)");
  value_option(c, "--smooth", "L",
               "lambda of the second-difference fairing of the projected points (default 1)");
  value_option(c, "--xyz", "OUT.xyz",
               "the fitted B-spline sampled at 10 x N points (default: OUT with .xyz)");
  add_projection_options(c);
  add_run_options(c);
  c.run = run_curve;
  return c;
}

}  // namespace lsproj::cli
