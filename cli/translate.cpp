// lsproj translate IN -o OUT: lsproj::translate_file (<lsproj/jobs.hpp>), a point file converted to
// the format OUT's extension names.
#include "cli/command.hpp"

#include <cstdio>
#include <memory>

namespace lsproj::cli {

namespace {

struct TranslateArgs {
  std::string input, output;
  RunArgs run;
};

int run_translate(const TranslateArgs& a) {
  const Common c = common_from(ProjectionArgs{}, a.run);
  const std::string &input = a.input, &output = a.output;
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
  auto a = std::make_shared<TranslateArgs>();
  Command c;
  c.app = app.add_subcommand(
      "translate", "Convert a point file to another format, keeping every attribute the target holds");
  c.app->add_option("INPUT", a->input, "the point file (.ply .xyz .txt .pts .csv .las .laz .e57)")
      ->required();
  c.app
      ->add_option("-o,--output", a->output,
                   "the converted file, in the format its extension names (the same format keeps the input's "
                   "header and encoding)")
      ->type_name("OUTPUT")
      ->required();
  c.app->add_option("--chunk-size", a->run.chunk_size, "points per I/O chunk (default 65536)")
      ->type_name("N")
      ->check(kPositive)
      ->group("Run");
  c.app
      ->add_option(
          "--threads", a->run.threads,
          "threads decoding LAZ chunks and records (default: OMP_NUM_THREADS, else SLURM_CPUS_PER_TASK, "
          "else every hardware thread)")
      ->type_name("N")
      ->check(kCount)
      ->group("Run");
  c.app->add_option("--report", a->run.report, "points, the input's format, the attributes kept and dropped")
      ->type_name("FILE.json")
      ->group("Run");
  c.app->add_flag("--quiet", a->run.quiet, "no summary (dropped attributes are still named on stderr)")
      ->group("Run");
  add_scan_option(*c.app, a->run);
  c.run = [a] { return run_translate(*a); };
  return c;
}

}  // namespace lsproj::cli
