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
  const SpilledIndex built = index_spill(spill, plan.subtree_points, c, timer);
  const SpatialIndex& index = built.index;
  Prepared prep;
  prep.params = built.params;
  MappedBuffer moved(temp_dir, std::uint64_t{n} * 3 * sizeof(double));
  FastCounters fast;
  FarReads far;
  const RunStats stats = timer.time(
      "project", [&] { return thin_spilled(spill, index, plan, prep.params, c.run, moved, &fast, &far); });
  timer.time("write", [&] {
    MovedInInputOrder points(index, moved, plan, temp_dir);
    write_thinned(input, *sink, n, points, c);
  });
  prep.estimated_bytes = planned_out_of_core_bytes(plan, n, threads);
  report.set_prepared(c, prep);
  report["points"] = n;
  report.set_projection(stats, timer["project"], c.exact, fast);
  report.set_out_of_core(built.build, plan, temp_dir, far);
}

}  // namespace

OutOfCorePlan out_of_core_plan(std::size_t points, const Common& c, std::size_t emit_point_bytes) {
  const int threads = thread_count(c.run);
  const OutOfCorePlan plan = plan_out_of_core(points, c.memory_budget, threads, emit_point_bytes);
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
  ReadInput in = timer.time("read", [&] {
    return read_within_budget(input, c, temp_dir, [&](std::size_t points, std::size_t attribute_bytes) {
      return estimated_job_bytes(points, attribute_bytes) <= c.memory_budget;
    });
  });
  report["input"] = input;
  report["output"] = output;
  if (in.spill)
    thin_out_of_core(input, in, output, c, temp_dir, report, timer);
  else
    thin_in_memory(in.loaded, output, c, report, timer);
}

namespace {

int run_thin(const Args& a) {
  const Common c = common_from(a);
  RunReport report("thin", c.report);
  StageTimer timer;
  if (a.values.count("--plan")) {
    run_planned_part(a, c, "thin", report, timer);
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
  positional(c, "INPUT", "the scan (.ply .xyz .txt .pts .csv .las .laz)")->required(false);
  value_option(c, "-o,--output", "OUTPUT", "the thinned scan, in the format its extension names");
  add_projection_options(c);
  add_run_options(c);
  add_out_of_core_options(c, "'lsproj plan' (no INPUT, no -o)");
  c.run = run_thin;
  return c;
}

}  // namespace lsproj::cli
