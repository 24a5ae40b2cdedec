// contour_file: the contour of an image (spec §5.4): its thresholded pixels as a 2-D cloud, a circle
// projected onto it round after round, a closed B-spline, and the contour drawn over the image.
#include "io/bspline.hpp"
#include "io/image.hpp"
#include "ops/contour.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"

#include <lsproj/errors.hpp>

#include <filesystem>

namespace lsproj {

namespace {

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

}  // namespace

JobReport contour_file(const std::string& image_path, const std::string& output,
                       const ContourFileOptions& contour, const Params& params, const JobOptions& options) {
  require_valid(params);
  const ContourOptions& o = contour.contour;
  if (o.samples < 4 || o.samples > 10000000) throw UsageError("--samples expects an integer in [4, 10^7]");
  if (!(o.smoothing >= 0)) throw UsageError("--smooth expects a number >= 0");
  if (!(o.tolerance > 0)) throw UsageError("--tolerance expects a number > 0");
  if (o.max_rounds < 1 || o.max_rounds > 100000)
    throw UsageError("--rounds expects an integer in [1, 100000]");
  const auto& circle = contour.circle;
  if (circle && !((*circle)[2] > 0)) throw UsageError("--circle radius must be > 0");
  const double threshold = contour.threshold;
  const std::string png = contour.picture.empty()
                              ? std::filesystem::path(output).replace_extension(".png").string()
                              : contour.picture;
  const JobContext job(options);
  JobRecord report("contour", options.report);
  io::AtomicFile out(output), picture_file(png);  // both fail before the work when unwritable
  StageTimer timer;
  const auto inputs = timer.time("read", [&] {
    io::GreyImage img = io::read_grey_image(image_path);
    Cloud px = io::image_cloud(img, threshold, contour.boundary);
    if (px.empty())
      throw InputError(image_path, "", "no pixel is at or above the threshold " + std::to_string(threshold));
    return std::pair(std::move(img), std::move(px));
  });
  // Named references, not a structured binding: lambdas below capture them (clang 14).
  const auto& image = inputs.first;
  const auto& pixels = inputs.second;
  const Prepared prep = prepare(pixels, params, job, timer);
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
  return report.result();
}

}  // namespace lsproj
