// lsproj plan INPUT --parts N -o PLAN_DIR, lsproj thin|project --plan DIR --part I, and lsproj merge
// PLAN_DIR -o OUTPUT: the cluster jobs of <lsproj/jobs.hpp> (docs/cluster.md).
#include "cli/command.hpp"
#include "ops/jobs/jobs.hpp"

#include <cstdio>

namespace lsproj::cli {

namespace {

int run_plan(const Args& a) {
  const Common c = common_from(a);
  const std::string input = a.positional.at(0), dir = required(a, "-o");
  const std::size_t parts = count(a, "--parts", 0);
  const auto r = report_of(
      plan_job(input, dir, parts, c.params, c.job, value(a, "--queries").value_or(""), direction_from(a)));
  if (!c.quiet) {
    const bool projects = r["job"] == "project";
    const std::size_t n = r["parts"].size();
    std::printf(
        "planned %zu points into %zu parts in %s (h = %.4g, min-support %zu): run 'lsproj %s --plan %s "
        "--part I' for I in 0..%zu, then 'lsproj merge %s -o OUTPUT'\n",
        r["points"].get<std::size_t>(), n, dir.c_str(), r["params"]["h"].get<double>(),
        r["params"]["min_support"].get<std::size_t>(), projects ? "project" : "thin", dir.c_str(), n - 1,
        dir.c_str());
  }
  return 0;
}

int run_merge(const Args& a) {
  const Common c = common_from(a);
  const std::string output = required(a, "-o");
  const auto r = report_of(merge_plan(a.positional.at(0), output, c.job));
  if (!c.quiet) {
    const bool projects = r.contains("queries");
    std::printf("merged %zu parts (%zu %s) into %s\n", r["parts"].size(),
                r[projects ? "queries" : "points"].get<std::size_t>(), projects ? "projections" : "points",
                output.c_str());
  }
  return 0;
}

}  // namespace

int run_planned_part(const Args& a, const Common& c, const std::string& command) {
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
  const JobContext job(c.job);
  JobRecord record(command, c.job.report);
  StageTimer timer;
  std::size_t part = 0;
  if (a.has("--part")) {
    part = count(a, "--part", 0);
  } else {
    part = part_from_environment(command);
    record["part_from"] = "SLURM_ARRAY_TASK_ID";
  }
  part_job(required(a, "--plan"), part, projects, job, record, timer);
  record.finish(timer);
  print_summary(c, record.doc());
  return 0;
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
