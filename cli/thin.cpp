// lsproj thin INPUT -o OUTPUT: lsproj::thin_file (<lsproj/jobs.hpp>), or one part of a planned job.
#include "cli/command.hpp"

#include <memory>

namespace lsproj::cli {

namespace {

struct ThinArgs {
  std::optional<std::string> input;
  std::optional<std::string> output;
  ProjectionArgs projection;
  RunArgs run;
  PartArgs part;
};

int run_thin(const ThinArgs& a) {
  const Common c = common_from(a.projection, a.run);
  if (a.part.plan) {
    if (a.input)
      throw UsageError("thin --plan runs one part of a planned job: it takes no INPUT (the plan's)");
    if (a.output)
      throw UsageError(
          "thin --plan runs one part of a planned job: -o is the plan's (give it to lsproj plan; lsproj "
          "merge "
          "writes the output)");
    return run_planned_part(a.part, c, "thin", a.projection.given());
  }
  if (!a.input || !a.output) throw UsageError("thin needs INPUT and -o OUTPUT (or --plan DIR --part I)");
  print_summary(c, report_of(thin_file(*a.input, *a.output, c.params, c.job)));
  return 0;
}

}  // namespace

Command add_thin(CLI::App& app) {
  auto a = std::make_shared<ThinArgs>();
  Command c;
  c.app = app.add_subcommand("thin", "Denoise a scan: every point moved to its projection onto the cloud");
  c.app->add_option("INPUT", a->input, "the scan (.ply .xyz .txt .pts .csv .las .laz)");
  c.app->add_option("-o,--output", a->output, "the thinned scan, in the format its extension names")
      ->type_name("OUTPUT");
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  add_out_of_core_options(*c.app, a->run, a->part, "'lsproj plan' (no INPUT, no -o)");
  c.run = [a] { return run_thin(*a); };
  return c;
}

}  // namespace lsproj::cli
