// lsproj translate IN -o OUT: lsproj::translate_file (<lsproj/jobs.hpp>), a point file converted to
// the format OUT's extension names.
#include "cli/command.hpp"

#include <cstdio>

namespace lsproj::cli {

namespace {

int run_translate(const Args& a) {
  const Common c = common_from(a);
  const std::string input = a.positional.at(0), output = required(a, "-o");
  const auto r = report_of(translate_file(input, output, c.job));
  const auto& dropped = r["attributes_dropped"];
  if (!dropped.empty()) {  // lost data is said even with --quiet
    std::string names;
    for (const auto& d : dropped) names += (names.empty() ? "" : ", ") + d.get<std::string>();
    std::fprintf(stderr, "translate: %s holds no field for %zu attribute%s, not written: %s\n",
                 output.c_str(), dropped.size(), dropped.size() == 1 ? "" : "s", names.c_str());
  }
  if (!c.quiet)
    std::printf("translated %llu points from %s (%s) to %s\n",
                static_cast<unsigned long long>(r["points"].get<std::uint64_t>()), input.c_str(),
                r["from"].get<std::string>().c_str(), output.c_str());
  return 0;
}

}  // namespace

Command add_translate(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand(
      "translate", "Convert a point file to another format, keeping every attribute the target holds");
  positional(c, "INPUT", "the point file (.ply .xyz .txt .pts .csv .las .laz)");
  value_option(c, "-o,--output", "OUTPUT",
               "the converted file, in the format its extension names (the same format keeps the input's "
               "header and encoding)")
      ->required();
  value_option(c, "--chunk-size", "N", "points per I/O chunk (default 65536)")->group("Run");
  value_option(c, "--threads", "N",
               "threads decoding LAZ chunks and records (default: OMP_NUM_THREADS, else SLURM_CPUS_PER_TASK, "
               "else every hardware thread)")
      ->group("Run");
  value_option(c, "--report", "FILE.json", "points, the input's format, the attributes kept and dropped")
      ->group("Run");
  flag_option(c, "--quiet", "no summary (dropped attributes are still named on stderr)")->group("Run");
  c.run = run_translate;
  return c;
}

}  // namespace lsproj::cli
