// lsproj thin INPUT -o OUTPUT: lsproj::thin_file (<lsproj/jobs.hpp>), or one part of a planned job.
#include "cli/command.hpp"

namespace lsproj::cli {

namespace {

int run_thin(const Args& a) {
  const Common c = common_from(a);
  if (a.has("--plan")) return run_planned_part(a, c, "thin");
  if (a.positional.empty()) throw UsageError("thin needs INPUT and -o OUTPUT (or --plan DIR --part I)");
  const JobReport r = thin_file(a.positional.at(0), required(a, "-o"), c.params, c.job);
  print_summary(c, report_of(r));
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
