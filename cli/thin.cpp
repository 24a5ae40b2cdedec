// lsproj thin INPUT -o OUTPUT: every point moved to its projection onto the cloud (spec §5.1), every
// attribute and the file's header kept. A job over the memory budget runs out of core
// (ops/thin_out_of_core.hpp) with the same output bytes.
#include "ops/thin.hpp"
#include "cli/command.hpp"
#include "cli/report.hpp"
#include "engine/auto_params.hpp"
#include "engine/memory.hpp"
#include "io/format.hpp"
#include "ops/plan.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/errors.hpp>

#include <tbb/task_arena.h>

#include <cstdlib>
#include <filesystem>

namespace lsproj::cli {

namespace {

// The input as read: in memory while the in-memory job fits the budget, else spilled to
// temporary files from the chunk that crossed it on.
struct ReadInput {
  io::LoadedCloud loaded;  // the points (none once spilled); the schema and layout always
  std::unique_ptr<PointSpill> spill;
};

ReadInput read_within_budget(const std::string& input, const Common& c, const std::string& temp_dir) {
  auto source = io::open_source(input);
  ReadInput r;
  r.loaded.cloud = source->schema();
  std::size_t attribute_bytes = 0;
  for (const auto& a : r.loaded.cloud.attributes) attribute_bytes += size_of(a.type());
  Cloud chunk = source->schema();
  const auto progress = progress_line(c, "reading");
  while (source->read(chunk, c.chunk) > 0) {
    if (r.spill) {
      r.spill->add(chunk.view());
      if (progress) progress(r.spill->size(), 0);
      continue;
    }
    r.loaded.cloud.append(chunk);
    if (progress) progress(r.loaded.cloud.size(), 0);
    if (!c.exact && c.memory_budget > 0 &&
        estimated_job_bytes(r.loaded.cloud.size(), attribute_bytes) > c.memory_budget) {
      r.spill = std::make_unique<PointSpill>(temp_dir);
      r.spill->add(r.loaded.cloud.view());
      r.loaded.cloud = source->schema();
    }
  }
  r.loaded.layout = source->layout();
  if (r.spill) r.spill->finish();
  const std::size_t n = r.spill ? r.spill->size() : r.loaded.cloud.size();
  if (progress && n > 0) progress(n, n);
  if (!r.spill && r.loaded.cloud.empty()) throw InputError(input, "", "the cloud has no points");
  return r;
}

void thin_in_memory(io::LoadedCloud& loaded, const std::string& output, const Common& c, RunReport& report,
                    StageTimer& timer) {
  Cloud& cloud = loaded.cloud;
  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, cloud.bounds());
  Prepared prep = prepare(cloud, c, timer);
  FastCounters fast;
  const RunStats stats = timer.time(
      "project", [&] { return thin_in_place(cloud, prep.params, c.run, prep.index_or_null(), &fast); });
  prep.index.reset();  // its memory is not needed for writing
  timer.time("write", [&] { io::write_chunks(*sink, cloud, c.chunk); });
  report.set_prepared(c, prep);
  report["points"] = cloud.size();
  report.set_projection(stats, timer["project"], c.exact, fast);
}

// The out-of-core job: the index built from the spill, each subtree projected in turn, and the
// output written in input order from a second read of the input (its attributes and records).
void thin_out_of_core(const std::string& input, ReadInput& in, const std::string& output, const Common& c,
                      const std::string& temp_dir, RunReport& report, StageTimer& timer) {
  PointSpill& spill = *in.spill;
  const std::size_t n = spill.size();
  const int threads = thread_count(c.run);
  const OutOfCorePlan plan = out_of_core_plan(n, c);
  if (!std::filesystem::is_regular_file(input))
    throw UsageError("'" + input + "' is over the memory budget and not a regular file: an out-of-core job " +
                     "reads its input twice (give a file, or a larger --memory)");
  auto sink = io::open_sink(output, in.loaded.cloud, n, in.loaded.layout, spill.bounds());
  tbb::task_arena arena(threads);
  OutOfCoreBuildStats build;
  const SpatialIndex index = timer.time("index", [&] {
    OutOfCoreBuild how;
    how.subtree_points = plan.subtree_points;
    how.progress = progress_line(c, "indexing (subtrees)");
    return arena.execute([&] { return build_out_of_core_index(spill, how, &build); });
  });
  Prepared prep;
  timer.time("spacing", [&] {
    prep.params = resolve(c.params, spill.columns(), index, c.run, [&] { spill.release_pages(); });
    spill.release_pages();
    index.release_pages();
  });
  MappedBuffer moved(temp_dir, std::uint64_t{n} * 3 * sizeof(double));
  FastCounters fast;
  const RunStats stats =
      timer.time("project", [&] { return thin_spilled(spill, index, prep.params, c.run, moved, &fast); });
  timer.time("write", [&] {
    MovedInInputOrder points(index, moved, plan, temp_dir);
    write_thinned(input, *sink, n, points, c);
  });
  prep.estimated_bytes = planned_out_of_core_bytes(plan, n, threads);
  report.set_prepared(c, prep);
  report["points"] = n;
  report.set_projection(stats, timer["project"], c.exact, fast);
  const TempTraffic traffic = temp_traffic();
  report["out_of_core"] = {{"subtrees", build.subtrees},
                           {"subtree_points", plan.subtree_points},
                           {"streamed_levels", build.streamed_levels},
                           {"selection_passes", build.selection_passes},
                           {"emit_points", plan.emit_points},
                           {"temp_dir", temp_dir},
                           {"temp_bytes_written", traffic.written},
                           {"temp_bytes_read", traffic.read},
                           {"page_faults_major", major_page_faults()}};
}

}  // namespace

OutOfCorePlan out_of_core_plan(std::size_t points, const Common& c) {
  const int threads = thread_count(c.run);
  const OutOfCorePlan plan = plan_out_of_core(points, c.memory_budget, threads);
  if (plan.subtree_points == 0)
    throw UsageError("the memory budget of " + gigabytes(c.memory_budget) + " is too small for " +
                     std::to_string(points) +
                     " points even out of core: the smallest budget that works is --memory " +
                     std::to_string(smallest_out_of_core_budget(points, threads) / (1 << 20) + 1) + "M");
  return plan;
}

void write_thinned(const std::string& input, io::ChunkSink& sink, std::size_t n, MovedInInputOrder& moved,
                   const Common& c) {
  auto source = io::open_source(input);
  Cloud chunk = source->schema();
  std::size_t next = 0;
  const auto progress = progress_line(c, "writing");
  while (source->read(chunk, c.chunk) > 0) {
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

void thin_file(const std::string& input, const std::string& output, const Common& c, RunReport& report,
               StageTimer& timer) {
  const std::string temp_dir = temp_dir_for(c.temp_dir, output);
  ReadInput in = timer.time("read", [&] { return read_within_budget(input, c, temp_dir); });
  report["input"] = input;
  report["output"] = output;
  if (in.spill)
    thin_out_of_core(input, in, output, c, temp_dir, report, timer);
  else
    thin_in_memory(in.loaded, output, c, report, timer);
}

namespace {

// Part I of a plan (lsproj plan): the part from --part, else from SLURM_ARRAY_TASK_ID.
void thin_part(const Args& a, const Common& c, RunReport& report, StageTimer& timer) {
  if (!a.positional.empty() || a.values.count("-o"))
    throw UsageError(
        "thin --plan runs one part of a planned job: it takes neither INPUT nor -o (lsproj merge writes the "
        "output)");
  for (const char* key :
       {"--fit", "--scale", "--scale-factor", "--eps", "--max-iters", "--min-support", "--preset"})
    if (a.values.count(key))
      throw UsageError(std::string(key) + " is fixed by the plan: give it to lsproj plan");
  std::size_t part = 0;
  if (a.values.count("--part")) {
    part = count(a, "--part", 0);
  } else if (const char* task = std::getenv("SLURM_ARRAY_TASK_ID")) {
    part = std::strtoull(task, nullptr, 10);
    report["part_from"] = "SLURM_ARRAY_TASK_ID";
  } else {
    throw UsageError("thin --plan needs --part I (or SLURM_ARRAY_TASK_ID in a Slurm array job)");
  }
  const Plan plan = timer.time("read", [&] { return read_plan(*value(a, "--plan")); });
  FastCounters fast;
  RunOptions run = c.run;
  const RunStats stats = timer.time("project", [&] { return run_part(plan, part, run, &fast); });
  report["plan"] = plan.dir;
  report["plan_id"] = plan.id;
  report["part"] = part;
  report["parts"] = plan.parts.size();
  report["points"] = plan.parts[part].points;
  report["threads"] = thread_count(c.run);
  report["threads_from"] = c.threads_from;
  report.set_projection(stats, timer["project"], false, fast);
}

int run_thin(const Args& a) {
  const Common c = common_from(a);
  RunReport report("thin", c.report);
  StageTimer timer;
  if (a.values.count("--plan")) {
    thin_part(a, c, report, timer);
  } else {
    if (a.positional.empty()) throw UsageError("thin needs INPUT and -o OUTPUT (or --plan DIR --part I)");
    thin_file(a.positional.at(0), required(a, "-o"), c, report, timer);
  }
  report.finish(timer);
  print_summary(c, report.doc());
  return 0;
}

}  // namespace

Command add_thin(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("thin", "Denoise a scan: every point moved to its projection onto the cloud");
  positional(c, "INPUT", "the scan (.ply .xyz .txt .pts .csv .las)")->required(false);
  value_option(c, "-o,--output", "OUTPUT", "the thinned scan, in the format its extension names");
  add_projection_options(c);
  add_run_options(c);
  value_option(c, "--temp", "DIR",
               "where an out-of-core job keeps its temporary files (default: the output's directory); "
               "they are unlinked as soon as created, so nothing is left behind")
      ->group("Run");
  value_option(c, "--plan", "DIR", "run one part of a job planned by 'lsproj plan' (no INPUT, no -o)")
      ->group("Cluster");
  value_option(c, "--part", "I", "the part to run (default: SLURM_ARRAY_TASK_ID)")->group("Cluster");
  c.run = run_thin;
  return c;
}

}  // namespace lsproj::cli
