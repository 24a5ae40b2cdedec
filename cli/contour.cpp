// lsproj contour --image IMAGE --threshold T -o OUT.json: the contour of an image (spec §5.4): its
// thresholded pixels as a 2-D cloud, a circle projected onto it round after round, a closed B-spline,
// and the contour drawn over the image.
#include "cli/command.hpp"

#include <cstdio>

namespace lsproj::cli {

namespace {

ContourOptions contour_options_from(const Args& a) {
  ContourOptions o;
  o.samples = samples_of(a, o.samples);
  o.smoothing = smoothing_of(a);
  o.tolerance = number(a, "--tolerance", o.tolerance);
  const std::size_t rounds = count(a, "--rounds", static_cast<std::size_t>(o.max_rounds));
  if (rounds < 1 || rounds > 100000) throw UsageError("--rounds expects an integer in [1, 100000]");
  o.max_rounds = static_cast<int>(rounds);
  return o;
}

int run_contour(const Args& a) {
  const Common c = common_from(a);
  ContourFileOptions o;
  o.contour = contour_options_from(a);
  if (!value(a, "--threshold")) throw UsageError("missing --threshold");
  o.threshold = number(a, "--threshold", 0.0);
  o.boundary = a.flag("--boundary");
  if (const auto circle = numbers_of(a, "--circle", 3, "CX,CY,R"))
    o.circle = {(*circle)[0], (*circle)[1], (*circle)[2]};
  o.picture = value(a, "--png").value_or("");
  const auto r = report_of(contour_file(required(a, "--image"), required(a, "-o"), o, c.params, c.job));
  if (!c.quiet) {
    const auto& changes = r["changes"];
    std::fprintf(stderr, "contour: %zu pixels, %d rounds (%s), last change %.3g\n",
                 r["pixels"].get<std::size_t>(), r["rounds"].get<int>(),
                 r["converged"].get<bool>() ? "converged" : "round limit",
                 changes.empty() ? 0.0 : changes.back().get<double>());
  }
  return 0;
}

}  // namespace

Command add_contour(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("contour", "The contour of a greyscale image as a closed B-spline");
  value_option(c, "--image", "IMAGE.pgm|png", "the image (PGM or PNG, greyscale or colour read as grey)")
      ->required();
  value_option(c, "--threshold", "T", "pixels at or above T (0-255) form the 2-D cloud")->required();
  value_option(c, "-o,--output", "OUT.json", "the start and final curves, the rounds and the B-spline")
      ->required();
  value_option(c, "--circle", "CX,CY,R",
               "the starting circle in pixels (default: about the cloud's bounding box)");
  flag_option(c, "--boundary", "only the pixels on the thresholded region's boundary");
  value_option(c, "--png", "OUT.png", "the contour drawn over the image (default: OUT with .png)");
  value_option(c, "--samples", "N", "points along the curve (default 128)");
  value_option(c, "--smooth", "L", "lambda of the fairing of the projected points, each round (default 1)");
  value_option(c, "--tolerance", "D", "stop when no sample moves farther than D pixels (default 0.01)");
  value_option(c, "--rounds", "K", "round limit (default 200)");
  add_projection_options(c);
  add_run_options(c);
  c.run = run_contour;
  return c;
}

}  // namespace lsproj::cli
