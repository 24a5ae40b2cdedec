// lsproj contour --image IMAGE --threshold T -o OUT.json: the contour of an image (spec §5.4): its
// thresholded pixels as a 2-D cloud, a circle projected onto it round after round, a closed B-spline,
// and the contour drawn over the image.
#include "ops/contour.hpp"
#include "cli/command.hpp"
#include "io/bspline.hpp"
#include "io/image.hpp"
#include "ops/jobs/context.hpp"
#include "ops/jobs/report.hpp"
#include "ops/jobs/stages.hpp"

#include <lsproj/errors.hpp>

namespace lsproj::cli {

namespace {

ContourOptions contour_options_from(const Args& a) {
  ContourOptions o;
  o.samples = samples_of(a, o.samples);
  o.smoothing = smoothing_of(a);
  o.tolerance = number(a, "--tolerance", o.tolerance);
  if (!(o.tolerance > 0)) throw UsageError("--tolerance expects a number > 0");
  const std::size_t rounds = count(a, "--rounds", static_cast<std::size_t>(o.max_rounds));
  if (rounds < 1 || rounds > 100000) throw UsageError("--rounds expects an integer in [1, 100000]");
  o.max_rounds = static_cast<int>(rounds);
  return o;
}

// The contour in red over the image, its starting circle in blue.
io::Picture draw_contour(const io::GreyImage& image, const ContourResult& r, std::size_t samples) {
  io::Picture picture = io::Picture::from_grey(image);
  auto draw = [&](const std::vector<Vec3>& poly, io::Rgb colour) {
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vec3 &p = poly[i], &q = poly[(i + 1) % poly.size()];
      picture.line(p.x(), p.y(), q.x(), q.y(), 1.5, colour);
    }
  };
  draw(r.start, {60, 120, 255});
  draw(sample_curve(r.curve, 8 * samples), {255, 40, 40});
  return picture;
}

int run_contour(const Args& a) {
  const Common c = common_from(a);
  const std::string image_path = required(a, "--image"), output = required(a, "-o");
  const std::string png = value(a, "--png").value_or(with_extension(output, ".png"));
  if (!value(a, "--threshold")) throw UsageError("missing --threshold");
  const double threshold = number(a, "--threshold", 0.0);
  const ContourOptions o = contour_options_from(a);
  const auto circle = numbers_of(a, "--circle", 3, "CX,CY,R");
  if (circle && !((*circle)[2] > 0)) throw UsageError("--circle radius must be > 0");
  const JobContext job(c.job);
  JobRecord report("contour", c.job.report);
  io::AtomicFile out(output), picture_file(png);  // both fail before the work when unwritable
  StageTimer timer;
  const auto [image, pixels] = timer.time("read", [&] {
    io::GreyImage img = io::read_grey_image(image_path);
    Cloud px = io::image_cloud(img, threshold, a.flag("--boundary"));
    if (px.empty())
      throw InputError(image_path, "", "no pixel is at or above the threshold " + std::to_string(threshold));
    return std::pair(std::move(img), std::move(px));
  });
  const Prepared prep = prepare(pixels, c.params, job, timer);
  // Default start: the circle about the cloud's bounding box centre through its corners' reach.
  const Bounds b = pixels.bounds();
  const Vec3 centre = circle ? Vec3((*circle)[0], (*circle)[1], 0.0) : Vec3((b.min + b.max) / 2);
  const double radius = circle ? (*circle)[2] : std::max(0.5, 0.5 * (b.max - b.min).head<2>().maxCoeff());
  const ContourResult r = timer.time("project", [&] {
    return fit_contour(pixels.view(), circle_points(centre, radius, o.samples), prep.params, o, job.run(),
                       prep.index_or_null());
  });
  timer.time("write", [&] {
    json doc;
    doc["image"] = image_path;
    doc["threshold"] = threshold;
    doc["rounds"] = r.rounds;
    doc["converged"] = r.converged;
    doc["start"] = io::points_json(r.start);
    doc["points"] = io::points_json(r.points);
    doc["bspline"] = io::bspline_json(r.curve);
    picture_file.write(draw_contour(image, r, o.samples).png());
    out.write(doc.dump(1) + "\n");
    picture_file.commit();
    out.commit();
  });

  report["image"] = image_path;
  report["size"] = {image.width, image.height};
  report["threshold"] = threshold;
  report["pixels"] = pixels.size();
  report["output"] = output;
  report["picture"] = png;
  report.set_prepared(job, prep.params, prep.estimated_bytes);
  report["rounds"] = r.rounds;
  report["converged"] = r.converged;
  report["changes"] = r.changes;
  report.finish(timer);
  if (!c.quiet)
    std::fprintf(stderr, "contour: %zu pixels, %d rounds (%s), last change %.3g\n", pixels.size(), r.rounds,
                 r.converged ? "converged" : "round limit", r.changes.empty() ? 0.0 : r.changes.back());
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
