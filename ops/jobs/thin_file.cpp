// thin_file: every point moved to its projection onto the cloud (spec §5.1), every attribute and
// the file's header kept. A job over the memory budget runs out of core (ops/thin_out_of_core.hpp)
// with the same output bytes.
#include "engine/memory.hpp"
#include "engine/out_of_core/temp_storage.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"
#include "ops/thin.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/errors.hpp>

#include <filesystem>

namespace lsproj {

namespace {

void thin_in_memory(io::LoadedCloud& loaded, const std::string& output, const Params& params,
                    const JobContext& job, JobRecord& record, StageTimer& timer) {
  Cloud& cloud = loaded.cloud;
  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, cloud.bounds());
  Prepared prep = prepare(cloud, params, job, timer);
  FastCounters fast;
  const RunStats stats = timer.time(
      "project", [&] { return thin_in_place(cloud, prep.params, job.run(), prep.index_or_null(), &fast); });
  prep.index.reset();  // its memory is not needed for writing
  job.check_cancel();
  timer.time("write", [&] { io::write_chunks(*sink, cloud, job.chunk()); });
  record.set_prepared(job, prep.params, prep.estimated_bytes);
  record["points"] = cloud.size();
  record.set_projection(stats, timer["project"], job.options().exact, fast);
}

// The out-of-core job: the index built from the spill, each subtree projected in turn, and the
// output written in input order from a second read of the input (its attributes and records).
void thin_out_of_core(const std::string& input, ReadInput& in, const std::string& output,
                      const Params& params, const JobContext& job, const std::string& temp_dir,
                      JobRecord& record, StageTimer& timer) {
  PointSpill& spill = *in.spill;
  const std::size_t n = spill.size();
  const OutOfCorePlan plan = out_of_core_plan(n, job);
  if (!std::filesystem::is_regular_file(input))
    throw UsageError("'" + input + "' is over the memory budget and not a regular file: an out-of-core job " +
                     "reads its input twice (give a file, or a larger --memory)");
  auto sink = io::open_sink(output, in.loaded.cloud, n, in.loaded.layout, spill.bounds());
  const SpilledIndex built = index_spill(spill, plan.subtree_points, params, job, timer);
  const SpatialIndex& index = built.index;
  MovedInInputOrder moved(n, plan, temp_dir);
  FastCounters fast;
  FarReads far;
  const RunStats stats = timer.time("project", [&] {
    return thin_spilled(spill, index, plan, built.params, job.run(), moved, &fast, &far);
  });
  job.check_cancel();
  timer.time("write", [&] { write_thinned(input, *sink, n, moved, job); });
  record.set_prepared(job, built.params, planned_out_of_core_bytes(plan, n, job.threads()));
  record["points"] = n;
  record.set_projection(stats, timer["project"], job.options().exact, fast);
  record.set_out_of_core(built.build, plan, temp_dir, far);
}

}  // namespace

void thin_job(const std::string& input, const std::string& output, const Params& params,
              const JobContext& job, JobRecord& record, StageTimer& timer) {
  const std::string temp_dir = job.temp_dir_for(output);
  ReadInput in = timer.time("read", [&] {
    return read_within_budget(input, job, temp_dir, [&](std::size_t points, std::size_t attribute_bytes) {
      return estimated_job_bytes(points, attribute_bytes) <= job.memory_budget();
    });
  });
  record["input"] = input;
  record["output"] = output;
  if (in.spill)
    thin_out_of_core(input, in, output, params, job, temp_dir, record, timer);
  else
    thin_in_memory(in.loaded, output, params, job, record, timer);
}

JobReport thin_file(const std::string& input, const std::string& output, const Params& params,
                    const JobOptions& options) {
  require_valid(params);
  const JobContext job(options);
  JobRecord record("thin", options.report);
  StageTimer timer;
  thin_job(input, output, params, job, record, timer);
  record.finish(timer);
  return record.result();
}

}  // namespace lsproj
