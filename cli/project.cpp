// lsproj project --cloud CLOUD --queries QUERIES -o OUT: lsproj::project_file (<lsproj/jobs.hpp>),
// or one part of a planned projection.
#include "cli/command.hpp"

#include <memory>

namespace lsproj::cli {

namespace {

struct ProjectArgs {
  std::optional<std::string> cloud, queries, output, direction;
  ProjectionArgs projection;
  RunArgs run;
  PartArgs part;
};

int run_project(const ProjectArgs& a) {
  const Common c = common_from(a.projection, a.run);
  if (a.part.plan) {
    for (const auto& [given, name] : {std::pair(a.cloud.has_value(), "--cloud"),
                                      {a.queries.has_value(), "--queries"},
                                      {a.direction.has_value(), "--direction"},
                                      {a.output.has_value(), "-o"}})
      if (given)
        throw UsageError(std::string("project --plan runs one part of a planned job: ") + name +
                         " is the plan's (give it to lsproj plan; lsproj merge writes the output)");
    return run_planned_part(a.part, c, "project", a.projection.given());
  }
  if (!a.cloud) throw UsageError("missing --cloud");
  if (!a.queries) throw UsageError("missing --queries");
  if (!a.output) throw UsageError("missing -o");
  print_summary(c, report_of(project_file(*a.cloud, *a.queries, *a.output, c.params, c.job,
                                          direction_from(a.direction))));
  return 0;
}

}  // namespace

Command add_project(CLI::App& app) {
  auto a = std::make_shared<ProjectArgs>();
  Command c;
  c.app =
      app.add_subcommand("project", "Project query points onto a cloud (PointLSP, or DP along a direction)");
  c.app->add_option("--cloud", a->cloud, "the cloud projected onto (required but with --plan)")
      ->type_name("CLOUD");
  c.app->add_option("--queries", a->queries, "the points to project (required but with --plan)")
      ->type_name("QUERIES");
  c.app
      ->add_option(
          "-o,--output", a->output,
          "one point per query: p*, nx ny nz, t, iterations, support, stop (0 converged, 1 max-iters, 2 "
          "min-support); required but with --plan")
      ->type_name("OUT");
  c.app->add_option("--direction", a->direction, "directed projection along this vector (default: PointLSP)")
      ->type_name("X,Y,Z");
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  add_out_of_core_options(*c.app, a->run, a->part, "'lsproj plan --queries' (no --cloud, --queries, -o)");
  c.run = [a] { return run_project(*a); };
  return c;
}

}  // namespace lsproj::cli
