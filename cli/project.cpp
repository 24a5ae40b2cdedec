// lsproj project --cloud CLOUD --queries QUERIES -o OUT: lsproj::project_file (<lsproj/jobs.hpp>),
// or one part of a planned projection.
#include "cli/command.hpp"

namespace lsproj::cli {

namespace {

int run_project(const Args& a) {
  const Common c = common_from(a);
  if (a.has("--plan")) return run_planned_part(a, c, "project");
  const auto direction = direction_from(a);
  const JobReport r = project_file(required(a, "--cloud"), required(a, "--queries"), required(a, "-o"),
                                   c.params, c.job, direction);
  print_summary(c, report_of(r));
  return 0;
}

}  // namespace

Command add_project(CLI::App& app) {
  Command c;
  c.app =
      app.add_subcommand("project", "Project query points onto a cloud (PointLSP, or DP along a direction)");
  value_option(c, "--cloud", "CLOUD", "the cloud projected onto (required but with --plan)");
  value_option(c, "--queries", "QUERIES", "the points to project (required but with --plan)");
  value_option(c, "-o,--output", "OUT",
               "one point per query: p*, nx ny nz, t, iterations, support, stop (0 converged, 1 max-iters, 2 "
               "min-support); required but with --plan");
  value_option(c, "--direction", "X,Y,Z", "directed projection along this vector (default: PointLSP)");
  add_projection_options(c);
  add_run_options(c);
  add_out_of_core_options(c, "'lsproj plan --queries' (no --cloud, --queries, -o)");
  c.run = run_project;
  return c;
}

}  // namespace lsproj::cli
