// lsproj thin INPUT -o OUTPUT: every point moved to its projection onto the cloud (spec §5.1), every
// attribute and the file's header kept.
#include "ops/thin.hpp"
#include "cli/command.hpp"
#include "cli/report.hpp"

namespace lsproj::cli {

void thin_file(const std::string& input, const std::string& output, const Common& c, RunReport& report,
               StageTimer& timer) {
  auto loaded = timer.time("read", [&] { return load_nonempty(input, c.chunk); });
  Cloud& cloud = loaded.cloud;
  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, cloud.bounds());
  Prepared prep = prepare(cloud, c, timer);
  FastCounters fast;
  const RunStats stats = timer.time(
      "project", [&] { return thin_in_place(cloud, prep.params, c.run, prep.index_or_null(), &fast); });
  prep.index.reset();  // its memory is not needed for writing
  timer.time("write", [&] { io::write_chunks(*sink, cloud, c.chunk); });

  report["input"] = input;
  report["output"] = output;
  report.set_prepared(c, prep);
  report["points"] = cloud.size();
  report.set_projection(stats, timer["project"], c.exact, fast);
}

namespace {

int run_thin(const Args& a) {
  const Common c = common_from(a);
  RunReport report("thin", c.report);
  StageTimer timer;
  thin_file(a.positional.at(0), required(a, "-o"), c, report, timer);
  report.finish(timer);
  print_summary(c, report.doc());
  return 0;
}

}  // namespace

Command add_thin(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("thin", "Denoise a scan: every point moved to its projection onto the cloud");
  positional(c, "INPUT", "the scan (.ply .xyz .txt .pts .csv .las)");
  value_option(c, "-o,--output", "OUTPUT", "the thinned scan, in the format its extension names")->required();
  add_projection_options(c);
  add_run_options(c);
  c.run = run_thin;
  return c;
}

}  // namespace lsproj::cli
