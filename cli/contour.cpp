// lsproj contour --image IMAGE --threshold T -o OUT.json: lsproj::contour_file (<lsproj/jobs.hpp>),
// the contour of an image (spec §5.4) as a closed B-spline, drawn over the image.
#include "cli/command.hpp"

#include <cstdio>
#include <memory>

namespace lsproj::cli {

namespace {

struct ContourArgs {
  std::string image, output;
  std::optional<std::string> circle;
  int rounds = ContourOptions{}.max_rounds;
  ContourFileOptions options;
  ProjectionArgs projection;
  RunArgs run;
};

int run_contour(const ContourArgs& a) {
  const Common c = common_from(a.projection, a.run);
  ContourFileOptions o = a.options;
  o.contour.max_rounds = a.rounds;
  if (const auto circle = numbers_of(a.circle, "--circle", 3, "CX,CY,R"))
    o.circle = {(*circle)[0], (*circle)[1], (*circle)[2]};
  const auto r = report_of(contour_file(a.image, a.output, o, c.params, c.job));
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
  auto a = std::make_shared<ContourArgs>();
  ContourFileOptions& o = a->options;
  Command c;
  c.app = app.add_subcommand("contour", "The contour of a greyscale image as a closed B-spline");
  c.app->add_option("--image", a->image, "the image (PGM or PNG, greyscale or colour read as grey)")
      ->type_name("IMAGE.pgm|png")
      ->required();
  c.app->add_option("--threshold", o.threshold, "pixels at or above T (0-255) form the 2-D cloud")
      ->type_name("T")
      ->check(kFinite)
      ->required();
  c.app->add_option("-o,--output", a->output, "the start and final curves, the rounds and the B-spline")
      ->type_name("OUT.json")
      ->required();
  c.app
      ->add_option("--circle", a->circle,
                   "the starting circle in pixels (default: about the cloud's bounding box)")
      ->type_name("CX,CY,R");
  c.app->add_flag("--boundary", o.boundary, "only the pixels on the thresholded region's boundary");
  c.app->add_option("--png", o.picture, "the contour drawn over the image (default: OUT with .png)")
      ->type_name("OUT.png");
  c.app->add_option("--samples", o.contour.samples, "points along the curve (default 128)")
      ->type_name("N")
      ->check(kCount);
  c.app
      ->add_option("--smooth", o.contour.smoothing,
                   "lambda of the fairing of the projected points, each round (default 1)")
      ->type_name("L")
      ->check(kFinite);
  c.app
      ->add_option("--tolerance", o.contour.tolerance,
                   "stop when no sample moves farther than D pixels (default 0.01)")
      ->type_name("D")
      ->check(kFinite);
  c.app->add_option("--rounds", a->rounds, "round limit (default 200)")->type_name("K")->check(kCount);
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  c.run = [a] { return run_contour(*a); };
  return c;
}

}  // namespace lsproj::cli
