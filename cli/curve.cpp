// lsproj curve --cloud CLOUD --curve CURVE -o OUT.json: a curve onto a cloud (spec §5.3): sampled,
// LSP-projected, smoothed and interpolated by a B-spline; the B-spline densely sampled beside it.
#include "ops/curve.hpp"
#include "cli/command.hpp"
#include "io/bspline.hpp"
#include "ops/jobs/context.hpp"
#include "ops/jobs/report.hpp"
#include "ops/jobs/stages.hpp"

#include <lsproj/errors.hpp>

#include <filesystem>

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

// The curve file's samples: a B-spline (.json) sampled evenly in its parameter, or a polyline (any
// point format) sampled evenly by arc length.
std::vector<Vec3> curve_samples(const std::string& path, std::size_t samples, std::size_t chunk,
                                std::string& kind) {
  if (std::filesystem::path(path).extension() == ".json") {
    kind = "bspline";
    return sample_curve(io::read_bspline(path), samples);
  }
  kind = "polyline";
  const auto poly = io::read_cloud(path, chunk).cloud;
  if (poly.size() < 2) throw InputError(path, "", "a polyline needs at least 2 points");
  std::vector<Vec3> pts;
  for (std::size_t i = 0; i < poly.size(); ++i) pts.push_back(poly.point(i));
  if (!has_length(pts)) throw InputError(path, "", "the polyline has zero length (all its points coincide)");
  return sample_polyline(pts, samples);
}

int run_curve(const Args& a) {
  const Common c = common_from(a);
  const std::string cloud_path = required(a, "--cloud"), curve_path = required(a, "--curve"),
                    output = required(a, "-o");
  const std::string xyz = value(a, "--xyz").value_or(with_extension(output, ".xyz"));
  const std::size_t samples = samples_of(a, 200);
  const double lambda = smoothing_of(a);
  const JobContext job(c.job);
  JobRecord report("curve", c.job.report);
  io::AtomicFile out(output);
  StageTimer timer;
  std::string curve_kind;
  const auto [cloud, sampled] = timer.time("read", [&] {
    auto cl = load_nonempty(cloud_path, job);
    auto s = curve_samples(curve_path, samples, job.chunk(), curve_kind);
    return std::pair(std::move(cl), std::move(s));
  });
  auto sink = io::open_sink(xyz, Cloud{}, samples * 10, io::Layout{}, {});
  const Prepared prep = prepare(cloud.cloud, c.params, job, timer);
  const CurveResult r = timer.time("project", [&] {
    return curve_through(cloud.cloud.view(), sampled, prep.params, lambda, job.run(), prep.index_or_null());
  });
  timer.time("write", [&] {
    json doc;
    doc["samples"] = io::points_json(r.samples);
    doc["projected"] = io::points_json(r.projected);
    doc["smoothed"] = io::points_json(r.smoothed);
    doc["bspline"] = io::bspline_json(r.curve);
    out.write(doc.dump(1) + "\n");
    sink->write(cloud_of(sample_curve(r.curve, samples * 10)));
    sink->commit();
    out.commit();
  });

  report["cloud"] = cloud_path;
  report["curve"] = curve_path;
  report["curve_kind"] = curve_kind;
  report["output"] = output;
  report["sampled_output"] = xyz;
  report.set_prepared(job, prep.params, prep.estimated_bytes);
  report["samples"] = samples;
  report["smoothing"] = lambda;
  report["points"] = cloud.cloud.size();
  report.finish(timer);
  if (!c.quiet)
    std::fprintf(stderr, "curve: %zu samples projected onto %zu points, B-spline with %zu control points\n",
                 samples, cloud.cloud.size(), r.curve.control.size());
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
