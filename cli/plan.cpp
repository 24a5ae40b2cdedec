// lsproj plan INPUT --parts N -o PLAN_DIR: the shared part of a thinning job split across machines
// (ops/plan.hpp), built in one streaming pass: the index, the parameters and the parts.
#include "ops/plan.hpp"
#include "cli/command.hpp"
#include "cli/report.hpp"
#include "engine/auto_params.hpp"
#include "io/format.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/errors.hpp>

#include <tbb/task_arena.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace lsproj::cli {

namespace {

int run_plan(const Args& a) {
  const Common c = common_from(a);
  RunReport report("plan", c.report);
  StageTimer timer;
  const std::string input = a.positional.at(0), dir = required(a, "-o");
  const std::size_t parts = count(a, "--parts", 0);
  if (parts == 0) throw UsageError("--parts must be at least 1");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir, "cannot create the plan directory: " + ec.message());
  PointSpill spill(dir);
  timer.time("read", [&] {
    auto source = io::open_source(input);
    Cloud chunk = source->schema();
    const auto progress = progress_line(c, "reading");
    while (source->read(chunk, c.chunk) > 0) {
      spill.add(chunk.view());
      if (progress) progress(spill.size(), 0);
    }
    spill.finish();
  });
  const std::size_t n = spill.size();
  if (n == 0) throw InputError(input, "", "the cloud has no points");
  const int threads = thread_count(c.run);
  const OutOfCorePlan budget = out_of_core_plan(n, c);
  // Subtrees small enough that the parts can be balanced: at least 8 a part.
  const std::size_t subtree_points =
      std::max<std::size_t>(1, std::min(budget.subtree_points, n / (8 * parts)));
  tbb::task_arena arena(threads);
  OutOfCoreBuildStats build;
  const SpatialIndex index = timer.time("index", [&] {
    OutOfCoreBuild how;
    how.subtree_points = subtree_points;
    how.progress = progress_line(c, "indexing (subtrees)");
    return arena.execute([&] { return build_out_of_core_index(spill, how, &build); });
  });
  Plan plan;
  plan.dir = dir;
  plan.input = std::filesystem::absolute(input).string();
  plan.input_bytes = std::filesystem::file_size(input);
  plan.points = n;
  timer.time("spacing", [&] {
    plan.params = resolve(c.params, spill.columns(), index, c.run, [&] { spill.release_pages(); });
  });
  timer.time("balance",
             [&] { plan.parts = balance_parts(spill, index, plan.params, c.run, subtree_points, parts); });
  timer.time("write", [&] { write_plan(plan, spill, index); });
  const Plan written = read_plan(dir);
  report["input"] = input;
  report["plan"] = dir;
  report["plan_id"] = written.id;
  report["points"] = n;
  nlohmann::ordered_json part_rows = nlohmann::json::array();
  for (const PlanPart& p : written.parts)
    part_rows.push_back(
        {{"part", p.part}, {"points", p.points}, {"subtrees", p.subtrees.size()}, {"cost", p.cost}});
  report["parts"] = part_rows;
  Prepared prep;
  prep.params = written.params;
  report.set_prepared(c, prep);
  report.finish(timer);
  if (!c.quiet)
    std::printf(
        "planned %zu points into %zu parts in %s (h = %.4g, min-support %zu): run 'lsproj thin --plan %s "
        "--part I' "
        "for I in 0..%zu, then 'lsproj merge %s -o OUTPUT'\n",
        n, written.parts.size(), dir.c_str(), written.params.h, written.params.min_support, dir.c_str(),
        written.parts.size() - 1, dir.c_str());
  return 0;
}

int run_merge(const Args& a) {
  const Common c = common_from(a);
  RunReport report("merge", c.report);
  StageTimer timer;
  const std::string dir = a.positional.at(0), output = required(a, "-o");
  const Plan plan = read_plan(dir);
  std::error_code ec;
  if (std::filesystem::file_size(plan.input, ec) != plan.input_bytes || ec)
    throw InputError(plan.input, "", "the plan's input is missing or has changed since it was planned");
  MappedBuffer moved = timer.time("gather", [&] { return gather_parts(plan); });
  // The output's header and layout come from the input read to its end (a LAS file's EVLRs follow
  // its points), as thin has them.
  io::LoadedCloud head;
  Bounds bounds;
  timer.time("read", [&] {
    auto source = io::open_source(plan.input);
    head.cloud = source->schema();
    Cloud chunk = source->schema();
    std::size_t seen = 0;
    while (source->read(chunk, c.chunk) > 0) {
      const Bounds b = chunk.bounds();
      bounds.min = seen == 0 ? b.min : bounds.min.cwiseMin(b.min);
      bounds.max = seen == 0 ? b.max : bounds.max.cwiseMax(b.max);
      seen += chunk.size();
    }
    head.layout = source->layout();
    if (seen != plan.points) throw InputError(plan.input, "", "the input no longer holds the plan's points");
  });
  timer.time("write", [&] {
    const SpatialIndex index = SpatialIndex::open(dir);
    const OutOfCorePlan budget = plan_out_of_core(plan.points, c.memory_budget, thread_count(c.run));
    MovedInInputOrder points(index, moved, budget.emit_points ? budget : OutOfCorePlan{1, 1 << 20}, dir);
    auto sink = io::open_sink(output, head.cloud, plan.points, head.layout, bounds);
    write_thinned(plan.input, *sink, plan.points, points, c);
  });
  report["plan"] = dir;
  report["plan_id"] = plan.id;
  report["output"] = output;
  report["points"] = plan.points;
  nlohmann::ordered_json rows = nlohmann::json::array();
  double slowest = 0.0, sum = 0.0;
  for (const PlanPart& p : plan.parts) {
    const nlohmann::json r = nlohmann::json::parse(std::ifstream(part_report_path(plan, p.part)));
    const double s = r.at("seconds").get<double>();
    rows.push_back({{"part", p.part}, {"points", p.points}, {"cost", p.cost}, {"seconds", s}});
    slowest = std::max(slowest, s);
    sum += s;
  }
  report["parts"] = rows;
  report["load_balance"] = {
      {"slowest_seconds", slowest},
      {"mean_seconds", sum / static_cast<double>(plan.parts.size())},
      {"slowest_over_mean", sum > 0 ? slowest * static_cast<double>(plan.parts.size()) / sum : 0.0}};
  report.finish(timer);
  if (!c.quiet)
    std::printf("merged %zu parts (%zu points) into %s\n", plan.parts.size(), plan.points, output.c_str());
  return 0;
}

}  // namespace

Command add_plan(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("plan",
                             "Split a thinning job into parts for a cluster: index, parameters and parts");
  positional(c, "INPUT", "the scan (.ply .xyz .txt .pts .csv .las)");
  value_option(c, "--parts", "N", "how many parts (a Slurm array of N tasks)")->required();
  value_option(c, "-o,--output", "PLAN_DIR", "the plan's directory, on a file system every node sees")
      ->required();
  add_projection_options(c);
  add_run_options(c);
  c.run = run_plan;
  return c;
}

Command add_merge(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("merge", "Write the output of a planned job once every part has run");
  positional(c, "PLAN_DIR", "the plan's directory (lsproj plan)");
  value_option(c, "-o,--output", "OUTPUT", "the thinned scan, as 'lsproj thin INPUT -o OUTPUT' writes it")
      ->required();
  value_option(c, "--chunk-size", "N", "points per I/O chunk (default 65536)")->group("Run");
  value_option(c, "--memory", "SIZE", "memory budget (default 90 % of physical memory)")->group("Run");
  value_option(c, "--report", "FILE.json", "times, and each part's points and seconds (load balance)")
      ->group("Run");
  flag_option(c, "--quiet", "no summary")->group("Run");
  c.run = run_merge;
  return c;
}

}  // namespace lsproj::cli
