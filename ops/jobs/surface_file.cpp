// surface_file: a scan region fitted with a B-spline surface (docs/surface.md), written as JSON and,
// where asked, STEP, IGES, a viewing mesh and the parameterized points; all or none of them.
#include "io/atomic_file.hpp"
#include "io/bspline.hpp"
#include "io/cad.hpp"
#include "io/format.hpp"
#include "io/mesh.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"
#include "ops/surface/fit_surface.hpp"

#include <lsproj/errors.hpp>

#include <filesystem>
#include <memory>
#include <stdexcept>

namespace lsproj {

namespace {

std::vector<Vec3> read_boundary(const std::string& path, const JobContext& job) {
  const Cloud poly = io::read_cloud(path, job.chunk()).cloud;
  std::vector<Vec3> pts;
  for (std::size_t i = 0; i < poly.size(); ++i) pts.push_back(poly.point(i));
  return pts;
}

// The fit's report; the seconds per phase only where asked (the patch file's bytes do not depend on
// the run: its report leaves them out).
json report_json(const SurfaceResult& r, bool with_seconds) {
  const SurfaceFitReport& f = r.report;
  json trials = json::array();
  for (const auto& t : f.trials)
    trials.push_back({{"control_u", t.control_u},
                      {"control_v", t.control_v},
                      {"rms", t.rms},
                      {"gcv", t.gcv},
                      {"fold_overs", t.fold_overs}});
  json out = {{"rms", f.rms},
              {"max", f.max},
              {"points_used", f.points_used},
              {"points_outside", f.points_outside},
              {"points_far", f.points_far},
              {"iterations", f.iterations},
              {"converged", f.converged},
              {"base_moves", f.base_moves},
              {"corrections", f.corrections},
              {"fold_overs", f.fold_overs},
              {"control_u", r.surface.count_u},
              {"control_v", r.surface.count_v},
              {"corners", r.corners},
              {"trials", trials}};
  if (with_seconds) {
    json seconds = json::object();
    for (const auto& [phase, s] : f.seconds) seconds[phase] = s;
    out["seconds"] = seconds;
  }
  return out;
}

std::string mesh_of(const BSplineSurface& s, std::size_t resolution) {
  const std::size_t spans = std::max(s.count_u - static_cast<std::size_t>(s.degree_u),
                                     s.count_v - static_cast<std::size_t>(s.degree_v));
  const std::size_t n = resolution ? resolution : std::max<std::size_t>(64, 8 * spans);
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  for (std::size_t i = 0; i <= n; ++i)
    for (std::size_t j = 0; j <= n; ++j)
      vertices.push_back(s.at(static_cast<double>(i) / static_cast<double>(n),
                              static_cast<double>(j) / static_cast<double>(n)));
  const auto at = [&](std::size_t i, std::size_t j) { return static_cast<std::uint32_t>(i * (n + 1) + j); };
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return io::mesh_ply(vertices, triangles);
}

Cloud used_points(const CloudView& cloud, const SurfaceResult& r) {
  Cloud out;
  out.resize(r.used.size());
  const std::size_t u = out.add_attribute("u", ScalarType::f64), v = out.add_attribute("v", ScalarType::f64),
                    d = out.add_attribute("distance", ScalarType::f64);
  for (std::size_t k = 0; k < r.used.size(); ++k) {
    const Vec3 p = cloud.point(r.used[k]);
    out.x[k] = p.x();
    out.y[k] = p.y();
    out.z[k] = p.z();
    out.attributes[u].set(k, r.u[k]);
    out.attributes[v].set(k, r.v[k]);
    out.attributes[d].set(k, r.distance[k]);
  }
  return out;
}

void check_outputs(const SurfaceFileOptions& o) {
  if ((!o.step.empty() || !o.iges.empty()) && !io::cad_available())
    io::step_text({}, "");  // throws, saying how
  if (o.mesh_resolution > 4096) throw UsageError("--mesh-resolution expects at most 4096");
  if (!o.points.empty() && io::format_of(o.points) != io::Format::ply)
    throw UsageError("--points writes PLY (a .ply path): it carries u, v and distance per point");
  try {
    check_surface_options(o.surface);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

}  // namespace

JobReport surface_file(const std::string& cloud_path, const std::string& boundary_path,
                       const std::string& output, const Params& params, const SurfaceFileOptions& o,
                       const JobOptions& options) {
  require_valid(params);
  check_outputs(o);
  const JobContext job(options);
  JobRecord report("surface", options.report);
  // Every output opened (and so checked writable) before the work; committed together at the end.
  std::vector<std::unique_ptr<io::AtomicFile>> files;
  const auto open = [&](const std::string& path) -> io::AtomicFile* {
    if (path.empty()) return nullptr;
    files.push_back(std::make_unique<io::AtomicFile>(path));
    return files.back().get();
  };
  io::AtomicFile* json_out = open(output);
  io::AtomicFile* step_out = open(o.step);
  io::AtomicFile* iges_out = open(o.iges);
  io::AtomicFile* mesh_out = open(o.mesh);
  StageTimer timer;
  auto cloud = timer.time("read", [&] { return load_nonempty(cloud_path, job); });
  const auto boundary = timer.time("read", [&] { return read_boundary(boundary_path, job); });
  const Prepared prep = prepare(cloud.cloud, params, job, timer);
  SurfaceResult r = timer.time("fit", [&] {
    try {
      return fit_surface_on(cloud.cloud.view(), boundary, prep.params, o.surface, job.run(),
                            prep.index_or_null());
    } catch (const std::invalid_argument& e) {
      throw InputError(boundary_path, "", e.what());
    }
  });
  const BSplineSurface surface = io::round_for_cad(r.surface);
  timer.time("write", [&] {
    json doc = io::surface_json(surface);
    doc["report"] = report_json(r, false);
    json_out->write(doc.dump(1) + "\n");
    const auto name = [](const std::string& p) { return std::filesystem::path(p).filename().string(); };
    if (step_out) step_out->write(io::step_text(surface, name(o.step)));
    if (iges_out) iges_out->write(io::iges_text(surface, name(o.iges)));
    if (mesh_out) mesh_out->write(mesh_of(surface, o.mesh_resolution));
    if (!o.points.empty())
      io::write_cloud(o.points, used_points(cloud.cloud.view(), r), io::Layout{}, job.chunk());
    for (auto& f : files) f->commit();
  });

  report["cloud"] = cloud_path;
  report["boundary"] = boundary_path;
  report["output"] = output;
  for (const auto& [key, path] :
       {std::pair{"step", o.step}, {"iges", o.iges}, {"mesh", o.mesh}, {"points_output", o.points}})
    if (!path.empty()) report[key] = path;
  report.set_prepared(job, prep.params, prep.estimated_bytes);
  report["points"] = cloud.cloud.size();
  report["surface"] = report_json(r, true);
  report["degree"] = o.surface.degree;
  report["smoothing"] = o.surface.smoothing;
  report.finish(timer);
  return report.result();
}

}  // namespace lsproj
