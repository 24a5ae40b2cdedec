#include "ops/jobs/stages.hpp"

#include "engine/auto_params.hpp"
#include "engine/memory.hpp"
#include "engine/scheduler.hpp"
#include "ops/jobs/context.hpp"
#include "ops/jobs/report.hpp"
#include "ops/project_out_of_core.hpp"

#include <lsproj/errors.hpp>

#include <tbb/task_arena.h>

#include <cstdio>

namespace lsproj {

void require_valid(const Params& params) {
  if (auto err = validate(params); !err.empty()) throw UsageError(err);
}

std::string gigabytes(std::size_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f GiB", static_cast<double>(bytes) / (1u << 30));
  return buf;
}

std::size_t attribute_bytes_of(const Cloud& cloud) {
  std::size_t bytes = 0;
  for (const auto& a : cloud.attributes) bytes += size_of(a.type());
  return bytes;
}

Prepared prepare(const Cloud& cloud, const Params& params, const JobContext& job, StageTimer& timer,
                 std::size_t queries) {
  Prepared p;
  p.estimated_bytes = estimated_job_bytes(cloud.size(), attribute_bytes_of(cloud), queries);
  if (job.memory_budget() > 0 && p.estimated_bytes > job.memory_budget())
    throw UsageError("the job needs about " + gigabytes(p.estimated_bytes) + " in memory for " +
                     std::to_string(cloud.size()) + " points, above the memory budget of " +
                     gigabytes(job.memory_budget()) +
                     " (--memory; default 90 % of physical memory); only the fast path of thin and project " +
                     "runs out of core: the smallest budget that works here is --memory " +
                     std::to_string(p.estimated_bytes / (1 << 20) + 1) + "M");
  timer.time("index", [&] { p.index.emplace(build_index(cloud.view(), job.run())); });
  job.check_cancel();
  timer.time("spacing", [&] { p.params = resolve(params, cloud.view(), *p.index, job.run()); });
  return p;
}

ReadInput read_within_budget(const std::string& input, const JobContext& job, const std::string& temp_dir,
                             const std::function<bool(std::size_t, std::size_t)>& fits) {
  auto source = io::open_source(input, job.read_options());
  ReadInput r;
  r.loaded.cloud = source->schema();
  const std::size_t attribute_bytes = attribute_bytes_of(r.loaded.cloud);
  Cloud chunk = source->schema();
  const auto progress = job.progress("reading");
  while (source->read(chunk, job.chunk()) > 0) {
    job.check_cancel();
    if (r.spill) {
      r.spill->add(chunk.view());
      if (progress) progress(r.spill->size(), 0);
      continue;
    }
    r.loaded.cloud.append(chunk);
    if (progress) progress(r.loaded.cloud.size(), 0);
    if (job.may_go_out_of_core() && !fits(r.loaded.cloud.size(), attribute_bytes)) r.spill_loaded(temp_dir);
  }
  r.loaded.layout = source->layout();
  if (r.spill) r.spill->finish();
  if (progress && r.size() > 0) progress(r.size(), r.size());
  if (r.size() == 0) throw InputError(input, "", "the cloud has no points");
  return r;
}

void ReadInput::spill_loaded(const std::string& temp_dir) {
  spill = std::make_unique<PointSpill>(temp_dir);
  spill->add(loaded.cloud.view());
  loaded.cloud = loaded.cloud.empty_like();
}

SpilledIndex index_spill(PointSpill& spill, std::size_t subtree_points, const Params& params,
                         const JobContext& job, StageTimer& timer) {
  tbb::task_arena arena(job.threads());
  OutOfCoreBuildStats build;
  SpatialIndex index = timer.time("index", [&] {
    OutOfCoreBuild how;
    how.subtree_points = subtree_points;
    how.progress = job.progress("indexing (subtrees)");
    return arena.execute([&] { return build_out_of_core_index(spill, how, &build); });
  });
  job.check_cancel();
  const EngineParams resolved = timer.time("spacing", [&] {
    const EngineParams p = resolve(params, spill.columns(), index, job.run(), [&] { spill.release_pages(); });
    spill.release_pages();
    index.release_pages();
    return p;
  });
  return {std::move(index), resolved, build};
}

OutOfCorePlan out_of_core_plan(std::size_t points, const JobContext& job, std::size_t emit_point_bytes) {
  const OutOfCorePlan plan = plan_out_of_core(points, job.memory_budget(), job.threads(), emit_point_bytes);
  if (plan.subtree_points == 0)
    throw UsageError(
        "the memory budget of " + gigabytes(job.memory_budget()) + " is too small for " +
        std::to_string(points) + " points even out of core: the smallest budget that works is --memory " +
        std::to_string(smallest_out_of_core_budget(points, job.threads()) / (1 << 20) + 1) + "M");
  return plan;
}

FileSummary summarize_file(const std::string& path, const JobContext& job) {
  auto source = io::open_source(path, job.read_options());
  FileSummary s;
  s.schema = source->schema();
  Cloud chunk = source->schema();
  while (source->read(chunk, job.chunk()) > 0) {
    job.check_cancel();
    const Bounds b = chunk.bounds();
    s.bounds.min = s.points == 0 ? b.min : s.bounds.min.cwiseMin(b.min);
    s.bounds.max = s.points == 0 ? b.max : s.bounds.max.cwiseMax(b.max);
    s.bounds.empty = false;
    s.points += chunk.size();
  }
  s.layout = source->layout();
  return s;
}

io::LoadedCloud load_nonempty(const std::string& path, const JobContext& job) {
  auto loaded = io::read_cloud(path, job.chunk(), job.read_options());
  if (loaded.cloud.empty()) throw InputError(path, "", "the cloud has no points");
  return loaded;
}

void write_thinned(const std::string& input, io::ChunkSink& sink, std::size_t n, MovedInInputOrder& moved,
                   const JobContext& job) {
  auto source = io::open_source(input, job.read_options());
  Cloud chunk = source->schema();
  std::size_t next = 0;
  const auto progress = job.progress("writing");
  while (source->read(chunk, job.chunk()) > 0) {
    job.check_cancel();
    if (next + chunk.size() > n) break;
    moved.read(next, chunk.size(), chunk.x.data(), chunk.y.data(), chunk.z.data());
    sink.write(chunk);
    next += chunk.size();
    if (progress) progress(next, n);
  }
  if (next != n || chunk.size() != 0)
    throw InputError(
        input, "",
        "the file changed while it was being thinned (it no longer holds " + std::to_string(n) + " points)");
  sink.commit();
}

Cloud projection_cloud(const std::vector<Projection>& results) {
  Cloud out;
  const std::size_t nx = out.add_attribute("nx", ScalarType::f64),
                    ny = out.add_attribute("ny", ScalarType::f64),
                    nz = out.add_attribute("nz", ScalarType::f64),
                    t = out.add_attribute("t", ScalarType::f64),
                    it = out.add_attribute("iterations", ScalarType::u32),
                    sup = out.add_attribute("support", ScalarType::u32),
                    stop = out.add_attribute("stop", ScalarType::u8);
  out.resize(results.size());
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    out.x[i] = r.point.x();
    out.y[i] = r.point.y();
    out.z[i] = r.point.z();
    out.attributes[nx].set(i, r.direction.x());
    out.attributes[ny].set(i, r.direction.y());
    out.attributes[nz].set(i, r.direction.z());
    out.attributes[t].set(i, r.t);
    out.attributes[it].set(i, r.iterations);
    out.attributes[sup].set(i, static_cast<double>(r.support));
    out.attributes[stop].set(i, static_cast<double>(r.stop));
  }
  return out;
}

void write_projections(io::ChunkSink& sink, InputOrder& results, const JobContext& job) {
  std::vector<Projection> rows;
  const std::size_t chunk = job.chunk();
  for (std::size_t first = 0; first < results.size(); first += chunk) {
    job.check_cancel();
    const std::size_t n = std::min(chunk, results.size() - first);
    rows.resize(n);
    for (std::size_t k = 0; k < n; ++k)
      rows[k] = from_record(*static_cast<const ProjectionRecord*>(results.at(first + k)));
    sink.write(projection_cloud(rows));
  }
  sink.commit();
}

}  // namespace lsproj
