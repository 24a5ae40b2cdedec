// project_file: each query's projection onto the cloud (PointLSP, or DP along a direction) with its
// direction, t, passes, support and stop reason. Over the memory budget, the cloud and the queries
// are spilled and the queries projected subtree by subtree (ops/project_out_of_core.hpp).
#include "engine/memory.hpp"
#include "engine/out_of_core/temp_storage.hpp"
#include "engine/scheduler.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"
#include "ops/project_out_of_core.hpp"

#include <lsproj/errors.hpp>

namespace lsproj {

namespace {

// The cloud and the queries as read: both in memory while the in-memory job fits the budget, else
// the cloud spilled (engine/out_of_core/out_of_core_index.hpp) and the queries too.
struct ProjectInput {
  ReadInput cloud;
  Cloud queries;  // in memory
  std::unique_ptr<QuerySpill> spilled;
  bool out_of_core() const { return spilled != nullptr; }
  std::size_t query_count() const { return spilled ? spilled->size() : queries.size(); }
};

ProjectInput read_project_input(const std::string& cloud_path, const std::string& query_path,
                                const JobContext& job, const std::string& temp_dir) {
  ProjectInput in;
  in.cloud =
      read_within_budget(cloud_path, job, temp_dir, [&](std::size_t points, std::size_t attribute_bytes) {
        return estimated_job_bytes(points, attribute_bytes) <= job.memory_budget();
      });
  const std::size_t cloud_attribute_bytes = attribute_bytes_of(in.cloud.loaded.cloud);  // the schema's
  auto source = io::open_source(query_path);
  Cloud chunk = source->schema();
  const auto progress = job.progress("reading queries");
  const auto spill_queries = [&] {
    in.spilled = std::make_unique<QuerySpill>(temp_dir);
    in.spilled->add(in.queries.view());
    in.queries = Cloud();
  };
  if (in.cloud.spill) spill_queries();
  while (source->read(chunk, job.chunk()) > 0) {
    job.check_cancel();
    if (in.spilled) {
      in.spilled->add(chunk.view());
    } else {
      for (std::size_t k = 0; k < chunk.size(); ++k)
        in.queries.push_point(chunk.x[k], chunk.y[k], chunk.z[k]);
      if (job.may_go_out_of_core() && estimated_job_bytes(in.cloud.size(), cloud_attribute_bytes,
                                                          in.queries.size()) > job.memory_budget()) {
        in.cloud.spill_loaded(temp_dir);
        in.cloud.spill->finish();
        spill_queries();
      }
    }
    if (progress) progress(in.query_count(), 0);
  }
  if (in.spilled) in.spilled->finish();
  if (progress && in.query_count() > 0) progress(in.query_count(), in.query_count());
  return in;
}

void project_in_memory(const Cloud& cloud, const Cloud& queries, const std::optional<Vec3>& direction,
                       io::ChunkSink& sink, const Params& params, const JobContext& job, JobRecord& record,
                       StageTimer& timer) {
  const Prepared prep = prepare(cloud, params, job, timer, queries.size());
  FastCounters fast;
  const auto results = timer.time("project", [&] {
    return project_queries(cloud.view(), queries.view(), prep.params, direction, job.run(),
                           prep.index_or_null(), &fast);
  });
  job.check_cancel();
  timer.time("write", [&] {
    sink.write(projection_cloud(results));
    sink.commit();
  });
  record.set_prepared(job, prep.params, prep.estimated_bytes);
  record["points"] = cloud.size();
  record.set_projection(summarize(results), timer["project"], job.options().exact, fast);
}

// The out-of-core job: the index built from the cloud's spill, the queries sorted by the subtree
// they fall in and projected in that order, the results put back into query order and written.
void project_out_of_core(ProjectInput& in, const std::optional<Vec3>& direction, io::ChunkSink& sink,
                         const Params& params, const JobContext& job, const std::string& temp_dir,
                         JobRecord& record, StageTimer& timer) {
  PointSpill& spill = *in.cloud.spill;
  const std::size_t n = spill.size(), m = in.spilled->size();
  const OutOfCorePlan plan = out_of_core_plan(n, job, kEmitProjectionBytes);
  const SpilledIndex built = index_spill(spill, plan.subtree_points, params, job, timer);
  const SpatialIndex& index = built.index;
  const SortedQueries sorted =
      timer.time("sort", [&] { return sort_by_subtree(*in.spilled, index, plan.subtree_points, temp_dir); });
  InputOrder results(m, sizeof(ProjectionRecord), plan.emit_points, temp_dir);
  FastCounters fast;
  FarReads far;
  // A piece's queries and results (128 B each) within a quarter of the subtree's share.
  const std::size_t piece = std::max<std::size_t>(1, std::min(kProjectPiece, plan.subtree_points / 4));
  const RunStats stats = timer.time("project", [&] {
    return project_sorted(
        spill.columns(), index, sorted.view(), sorted.blocks, 0, m, piece, built.params, direction, job.run(),
        &fast, &far,
        [&] {
          spill.release_pages();
          sorted.records.release();
        },
        [&](std::uint32_t id, const ProjectionRecord& r) { results.put(id, &r); });
  });
  results.finish();
  job.check_cancel();
  timer.time("write", [&] { write_projections(sink, results, job); });
  record.set_prepared(job, built.params, planned_out_of_core_bytes(plan, n, job.threads()));
  record["points"] = n;
  record.set_projection(stats, timer["project"], job.options().exact, fast);
  record.set_out_of_core(built.build, plan, temp_dir, far);
}

}  // namespace

JobReport project_file(const std::string& cloud_path, const std::string& query_path,
                       const std::string& output, const Params& params, const JobOptions& options,
                       const std::optional<Vec3>& direction) {
  require_valid(params);
  if (direction && !(direction->norm() > 0)) throw UsageError("the direction must be non-zero");
  const JobContext job(options);
  JobRecord record("project", options.report);
  StageTimer timer;
  const std::string temp_dir = job.temp_dir_for(output);
  ProjectInput in =
      timer.time("read", [&] { return read_project_input(cloud_path, query_path, job, temp_dir); });
  auto sink = io::open_sink(output, projection_cloud({}), in.query_count(), io::Layout{}, {});
  record["cloud"] = cloud_path;
  record["queries"] = query_path;
  record["output"] = output;
  record["mode"] = direction ? "dp" : "lsp";
  if (direction) record["direction"] = {direction->x(), direction->y(), direction->z()};
  if (in.out_of_core())
    project_out_of_core(in, direction, *sink, params, job, temp_dir, record, timer);
  else
    project_in_memory(in.cloud.loaded.cloud, in.queries, direction, *sink, params, job, record, timer);
  record.finish(timer);
  return record.result();
}

}  // namespace lsproj
