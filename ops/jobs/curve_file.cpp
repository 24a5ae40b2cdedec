// curve_file: a curve onto a cloud (spec §5.3): sampled, LSP-projected, smoothed and interpolated
// by a B-spline, written as JSON; the B-spline densely sampled beside it.
#include "io/bspline.hpp"
#include "ops/curve.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"

#include <lsproj/errors.hpp>

#include <filesystem>

namespace lsproj {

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

}  // namespace

JobReport curve_file(const std::string& cloud_path, const std::string& curve_path, const std::string& output,
                     const Params& params, const CurveFileOptions& curve, const JobOptions& options) {
  require_valid(params);
  const std::size_t samples = curve.samples;
  const double lambda = curve.smoothing;
  if (samples < 4 || samples > 10000000) throw UsageError("--samples expects an integer in [4, 10^7]");
  if (!(lambda >= 0)) throw UsageError("--smooth expects a number >= 0");
  const std::string xyz = curve.sampled_output.empty()
                              ? std::filesystem::path(output).replace_extension(".xyz").string()
                              : curve.sampled_output;
  const JobContext job(options);
  JobRecord report("curve", options.report);
  io::AtomicFile out(output);
  StageTimer timer;
  std::string curve_kind;
  const auto inputs = timer.time("read", [&] {
    auto cl = load_nonempty(cloud_path, job);
    auto s = curve_samples(curve_path, samples, job.chunk(), curve_kind);
    return std::pair(std::move(cl), std::move(s));
  });
  // Named references, not a structured binding: lambdas below capture them (clang 14).
  const auto& cloud = inputs.first;
  const auto& sampled = inputs.second;
  auto sink = io::open_sink(xyz, Cloud{}, samples * 10, io::Layout{}, {});
  const Prepared prep = prepare(cloud.cloud, params, job, timer);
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
  report["control_points"] = r.curve.control.size();
  report.finish(timer);
  return report.result();
}

}  // namespace lsproj
