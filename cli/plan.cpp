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
  const OutOfCorePlan budget = out_of_core_plan(n, c);
  // Subtrees small enough that the parts can be balanced: at least 8 a part.
  const std::size_t subtree_points =
      std::max<std::size_t>(1, std::min(budget.subtree_points, n / (8 * parts)));
  const SpilledIndex built = index_spill(spill, subtree_points, c, timer);
  const SpatialIndex& index = built.index;
  Plan plan;
  plan.dir = dir;
  plan.input = std::filesystem::absolute(input).string();
  plan.input_bytes = std::filesystem::file_size(input);
  plan.points = n;
  plan.params = built.params;
  const CloudView cloud = spill.columns();
  const auto release = [&] { spill.release_pages(); };
  if (auto queries = value(a, "--queries")) {
    plan.queries_input = std::filesystem::absolute(*queries).string();
    plan.direction = direction_from(a);
    QuerySpill query_spill(dir);
    timer.time("read", [&] {
      auto source = io::open_source(*queries);
      Cloud chunk = source->schema();
      while (source->read(chunk, c.chunk) > 0) query_spill.add(chunk.view());
      query_spill.finish();
    });
    plan.queries = query_spill.size();
    const SortedQueries sorted =
        timer.time("sort", [&] { return sort_by_subtree(query_spill, index, subtree_points, dir); });
    const auto records = sorted.view();
    timer.time("balance", [&] {
      plan.parts = balance_parts(
          cloud, index, sorted.blocks,
          [&](std::uint64_t k) { return Vec3(records[k].p[0], records[k].p[1], records[k].p[2]); },
          plan.params, plan.direction, c.run, parts,
          [&] {
            release();
            sorted.records.release();
          });
    });
    timer.time("write", [&] { write_plan(plan, spill, index, &sorted); });
  } else {
    if (a.has("--direction")) throw UsageError("--direction is for a projection plan (with --queries)");
    const CloudView points = index.points();
    timer.time("balance", [&] {
      plan.parts = balance_parts(
          cloud, index, point_blocks(index, subtree_points), [&](std::uint64_t k) { return points.point(k); },
          plan.params, std::nullopt, c.run, parts, release);
    });
    timer.time("write", [&] { write_plan(plan, spill, index); });
  }
  const Plan written = read_plan(dir);
  report["input"] = input;
  report["plan"] = dir;
  report["plan_id"] = written.id;
  report["points"] = n;
  report["job"] = written.projects() ? "project" : "thin";
  if (written.projects()) report["queries"] = written.queries;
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
        "planned %zu points into %zu parts in %s (h = %.4g, min-support %zu): run 'lsproj %s --plan %s "
        "--part I' for I in 0..%zu, then 'lsproj merge %s -o OUTPUT'\n",
        n, written.parts.size(), dir.c_str(), written.params.h, written.params.min_support,
        written.projects() ? "project" : "thin", dir.c_str(), written.parts.size() - 1, dir.c_str());
  return 0;
}

// A thinning plan's output: the moved points put back into input order, the rest of each point and
// the header from the input read again, as thin writes them.
void merge_thinned(const Plan& plan, const std::string& output, const Common& c, StageTimer& timer) {
  std::error_code ec;
  if (std::filesystem::file_size(plan.input, ec) != plan.input_bytes || ec)
    throw InputError(plan.input, "", "the plan's input is missing or has changed since it was planned");
  MappedBuffer moved = timer.time("gather", [&] { return gather_parts(plan); });
  // The output's header and layout come from the input read to its end (a LAS file's EVLRs follow
  // its points), as thin has them.
  const FileSummary head = timer.time("read", [&] { return summarize_file(plan.input, c.chunk); });
  if (head.points != plan.points)
    throw InputError(plan.input, "", "the input no longer holds the plan's points");
  timer.time("write", [&] {
    const SpatialIndex index = SpatialIndex::open(plan.dir);
    const OutOfCorePlan budget = plan_out_of_core(plan.points, c.memory_budget, thread_count(c.run));
    MovedInInputOrder points(index, moved, budget.emit_points ? budget : OutOfCorePlan{1, 1 << 20}, plan.dir);
    auto sink = io::open_sink(output, head.schema, plan.points, head.layout, head.bounds);
    write_thinned(plan.input, *sink, plan.points, points, c);
  });
}

// A projection plan's output: every part's results put back into query order.
void merge_projections(const Plan& plan, const std::string& output, const Common& c, StageTimer& timer) {
  const OutOfCorePlan budget =
      plan_out_of_core(plan.points, c.memory_budget, thread_count(c.run), kEmitProjectionBytes);
  auto sink = io::open_sink(output, projection_cloud({}), plan.queries, io::Layout{}, {});
  InputOrder results(plan.queries, sizeof(ProjectionRecord),
                     budget.emit_points ? budget.emit_points : 1 << 20, plan.dir);
  timer.time("gather", [&] { gather_projections(plan, results); });
  timer.time("write", [&] { write_projections(*sink, results, c.chunk); });
}

// The part a task runs: --part, else the Slurm array's task id.
std::size_t part_of(const Args& a, const std::string& command, RunReport& report) {
  if (a.has("--part")) return count(a, "--part", 0);
  if (const char* task = std::getenv("SLURM_ARRAY_TASK_ID")) {
    report["part_from"] = "SLURM_ARRAY_TASK_ID";
    char* end = nullptr;
    const unsigned long long v = std::strtoull(task, &end, 10);
    if (*task == '\0' || *end != '\0')
      throw UsageError("SLURM_ARRAY_TASK_ID is not a part number: '" + std::string(task) + "'");
    return static_cast<std::size_t>(v);
  }
  throw UsageError(command + " --plan needs --part I (or SLURM_ARRAY_TASK_ID in a Slurm array job)");
}

int run_merge(const Args& a) {
  const Common c = common_from(a);
  RunReport report("merge", c.report);
  StageTimer timer;
  const std::string dir = a.positional.at(0), output = required(a, "-o");
  const Plan plan = read_plan(dir);
  if (plan.projects())
    merge_projections(plan, output, c, timer);
  else
    merge_thinned(plan, output, c, timer);
  report["plan"] = dir;
  report["plan_id"] = plan.id;
  report["output"] = output;
  report["points"] = plan.points;
  if (plan.projects()) report["queries"] = plan.queries;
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
    std::printf("merged %zu parts (%zu %s) into %s\n", plan.parts.size(),
                plan.projects() ? plan.queries : plan.points, plan.projects() ? "projections" : "points",
                output.c_str());
  return 0;
}

}  // namespace

void run_planned_part(const Args& a, const Common& c, const std::string& command, RunReport& report,
                      StageTimer& timer) {
  const bool projects = command == "project";
  const std::vector<std::string> inputs =
      projects ? std::vector<std::string>{"--cloud", "--queries", "--direction", "-o"}
               : std::vector<std::string>{"-o"};
  for (const std::string& key : inputs)
    if (a.has(key))
      throw UsageError(command + " --plan runs one part of a planned job: " + key +
                       " is the plan's (give it to lsproj plan; lsproj merge writes the output)");
  if (!a.positional.empty())
    throw UsageError(command + " --plan runs one part of a planned job: it takes no INPUT (the plan's)");
  for (const std::string& key : a.projection_keys)
    if (a.has(key)) throw UsageError(key + " is fixed by the plan: give it to lsproj plan");
  const std::size_t part = part_of(a, command, report);
  const Plan plan = timer.time("read", [&] { return read_plan(*value(a, "--plan")); });
  if (plan.projects() != projects)
    throw UsageError(plan.dir + " plans a " + (plan.projects() ? "projection" : "thinning") +
                     " job: run lsproj " + (plan.projects() ? "project" : "thin") + " --plan " + plan.dir +
                     " --part I");
  FastCounters fast;
  FarReads far;
  const RunStats stats = timer.time("project", [&] { return run_part(plan, part, c.run, &fast, &far); });
  report["plan"] = plan.dir;
  report["plan_id"] = plan.id;
  report["part"] = part;
  report["parts"] = plan.parts.size();
  report["points"] = plan.parts[part].points;
  report["threads"] = thread_count(c.run);
  report["threads_from"] = c.threads_from;
  report["far_pages_read"] = far.pages;
  report.set_projection(stats, timer["project"], false, fast);
}

Command add_plan(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand(
      "plan", "Split a thinning (or projection) job into parts for a cluster: index, parameters and parts");
  positional(c, "INPUT", "the scan (.ply .xyz .txt .pts .csv .las .laz)");
  value_option(c, "--parts", "N", "how many parts (a Slurm array of N tasks)")->required();
  value_option(c, "--queries", "QUERIES",
               "plan a projection of these points onto the cloud (lsproj project) instead of thinning it");
  value_option(c, "--direction", "X,Y,Z",
               "with --queries: directed projection along this vector (default: PointLSP)");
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
  value_option(c, "-o,--output", "OUTPUT",
               "the thinned scan, as 'lsproj thin INPUT -o OUTPUT' writes it (a projection plan: the "
               "projections, as 'lsproj project' writes them)")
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
