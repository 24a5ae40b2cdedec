// lsproj plan INPUT --parts N -o PLAN_DIR, lsproj thin|project --plan DIR --part I, and lsproj merge
// PLAN_DIR -o OUTPUT: the cluster jobs of <lsproj/jobs.hpp> (docs/cluster.md).
#include "cli/command.hpp"
#include "ops/jobs/jobs.hpp"

#include <cstdio>
#include <memory>

namespace lsproj::cli {

namespace {

struct PlanArgs {
  std::string input, output;
  std::size_t parts = 0;
  std::optional<std::string> queries, direction;
  ProjectionArgs projection;
  RunArgs run;
};

int run_plan(const PlanArgs& a) {
  const Common c = common_from(a.projection, a.run);
  const auto r = report_of(plan_job(a.input, a.output, a.parts, c.params, c.job, a.queries.value_or(""),
                                    direction_from(a.direction)));
  if (!c.quiet) {
    const bool projects = r["job"] == "project";
    const std::size_t n = r["parts"].size();
    std::printf(
        "planned %zu points into %zu parts in %s (h = %.4g, min-support %zu): run 'lsproj %s --plan %s "
        "--part I' for I in 0..%zu, then 'lsproj merge %s -o OUTPUT'\n",
        r["points"].get<std::size_t>(), n, a.output.c_str(), r["params"]["h"].get<double>(),
        r["params"]["min_support"].get<std::size_t>(), projects ? "project" : "thin", a.output.c_str(), n - 1,
        a.output.c_str());
  }
  return 0;
}

struct MergeArgs {
  std::string plan, output;
  RunArgs run;
};

int run_merge(const MergeArgs& a) {
  const Common c = common_from(ProjectionArgs{}, a.run);
  const auto r = report_of(merge_plan(a.plan, a.output, c.job));
  if (!c.quiet) {
    const bool projects = r.contains("queries");
    std::printf("merged %zu parts (%zu %s) into %s\n", r["parts"].size(),
                r[projects ? "queries" : "points"].get<std::size_t>(), projects ? "projections" : "points",
                a.output.c_str());
  }
  return 0;
}

}  // namespace

int run_planned_part(const PartArgs& part, const Common& c, const std::string& command,
                     const std::vector<std::string>& given) {
  for (const std::string& key : given)
    throw UsageError(key + " is fixed by the plan: give it to lsproj plan");
  const JobContext job(c.job);
  JobRecord record(command, c.job.report);
  StageTimer timer;
  std::size_t index = 0;
  if (part.part) {
    index = *part.part;
  } else {
    index = part_from_environment(command);
    record["part_from"] = "SLURM_ARRAY_TASK_ID";
  }
  part_job(*part.plan, index, command == "project", job, record, timer);
  record.finish(timer);
  print_summary(c, record.doc());
  return 0;
}

Command add_plan(CLI::App& app) {
  auto a = std::make_shared<PlanArgs>();
  Command c;
  c.app = app.add_subcommand(
      "plan", "Split a thinning (or projection) job into parts for a cluster: index, parameters and parts");
  c.app->add_option("INPUT", a->input, "the scan (.ply .xyz .txt .pts .csv .las .laz)")->required();
  c.app->add_option("--parts", a->parts, "how many parts (a Slurm array of N tasks)")
      ->type_name("N")
      ->check(kCount)
      ->required();
  c.app
      ->add_option("--queries", a->queries,
                   "plan a projection of these points onto the cloud (lsproj project) instead of thinning it")
      ->type_name("QUERIES");
  c.app
      ->add_option("--direction", a->direction,
                   "with --queries: directed projection along this vector (default: PointLSP)")
      ->type_name("X,Y,Z");
  c.app->add_option("-o,--output", a->output, "the plan's directory, on a file system every node sees")
      ->type_name("PLAN_DIR")
      ->required();
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  c.run = [a] { return run_plan(*a); };
  return c;
}

Command add_merge(CLI::App& app) {
  auto a = std::make_shared<MergeArgs>();
  Command c;
  c.app = app.add_subcommand("merge", "Write the output of a planned job once every part has run");
  c.app->add_option("PLAN_DIR", a->plan, "the plan's directory (lsproj plan)")->required();
  c.app
      ->add_option("-o,--output", a->output,
                   "the thinned scan, as 'lsproj thin INPUT -o OUTPUT' writes it (a projection plan: the "
                   "projections, as 'lsproj project' writes them)")
      ->type_name("OUTPUT")
      ->required();
  c.app->add_option("--chunk-size", a->run.chunk_size, "points per I/O chunk (default 65536)")
      ->type_name("N")
      ->check(kPositive)
      ->group("Run");
  c.app->add_option("--memory", a->run.memory, "memory budget (default 90 % of physical memory)")
      ->type_name("SIZE")
      ->group("Run");
  c.app->add_option("--report", a->run.report, "times, and each part's points and seconds (load balance)")
      ->type_name("FILE.json")
      ->group("Run");
  c.app->add_flag("--quiet", a->run.quiet, "no summary")->group("Run");
  c.run = [a] { return run_merge(*a); };
  return c;
}

}  // namespace lsproj::cli
