// lsproj translate IN -o OUT: a point file converted to the format OUT's extension names, streamed
// in two passes (the count, bounds and layout, then the points; one for LAZ into LAS or LAZ), every attribute
// carried as far as the target holds it. Between files of one format the header, its records and the encoding
// stay (LAS: version, point format, scale, offset, VLRs and EVLRs).
#include "cli/command.hpp"
#include "cli/report.hpp"
#include "io/format.hpp"
#include "io/las.hpp"

#include <lsproj/errors.hpp>

#include <cstdio>

namespace lsproj::cli {

namespace {

bool is_las(const std::string& path) {
  try {
    const io::Format f = io::format_of(path);
    return f == io::Format::las || f == io::Format::laz;
  } catch (const InputError&) {
    return false;
  }
}

// What the writer needs before the points. A LAZ input read into LAS or LAZ keeps its layout, whose
// header already gives the count (and whose EVLRs the reader has read with the chunk table): no
// first pass, which would decode every chunk once more. Else a pass for the count and the bounds.
FileSummary scan_for_translate(const std::string& input, const std::string& output, std::size_t chunk) {
  if (io::format_of(input) == io::Format::laz && is_las(output)) {
    const auto source = io::open_source(input);
    FileSummary s;
    s.schema = source->schema();
    s.layout = source->layout();
    s.points = io::las_point_count(std::get<io::LasLayout>(s.layout));
    return s;
  }
  return summarize_file(input, chunk);
}

int run_translate(const Args& a) {
  const Common c = common_from(a);
  const std::string input = a.positional.at(0), output = required(a, "-o");
  RunReport report("translate", c.report);
  StageTimer timer;
  const FileSummary s = timer.time("scan", [&] { return scan_for_translate(input, output, c.chunk); });
  auto sink = io::open_sink(output, s.schema, s.points, s.layout, s.bounds);
  const std::vector<std::string> dropped = sink->dropped();
  timer.time("write", [&] {
    auto source = io::open_source(input);
    Cloud chunk = source->schema();
    std::uint64_t written = 0;
    while (source->read(chunk, c.chunk) > 0) {
      if (written + chunk.size() > s.points) break;
      sink->write(chunk);
      written += chunk.size();
    }
    if (written != s.points || chunk.size() != 0)
      throw InputError(input, "", "the file changed while it was being translated");
    sink->commit();
  });
  nlohmann::ordered_json kept = nlohmann::json::array(), lost = nlohmann::json::array();
  for (const auto& at : s.schema.attributes)
    (std::find(dropped.begin(), dropped.end(), at.name()) == dropped.end() ? kept : lost)
        .push_back(at.name());
  report["input"] = input;
  report["output"] = output;
  report["points"] = s.points;
  report["from"] = io::describe(s.layout);
  report["attributes_kept"] = kept;
  report["attributes_dropped"] = lost;
  report.finish(timer);
  if (!dropped.empty()) {  // lost data is said even with --quiet
    std::string names;
    for (const auto& d : dropped) names += (names.empty() ? "" : ", ") + d;
    std::fprintf(stderr, "translate: %s holds no field for %zu attribute%s, not written: %s\n",
                 output.c_str(), dropped.size(), dropped.size() == 1 ? "" : "s", names.c_str());
  }
  if (!c.quiet)
    std::printf("translated %llu points from %s (%s) to %s\n", static_cast<unsigned long long>(s.points),
                input.c_str(), io::describe(s.layout).c_str(), output.c_str());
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
