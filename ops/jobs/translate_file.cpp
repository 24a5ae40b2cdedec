// translate_file: a point file converted to the format the output's extension names, streamed in two
// passes (the count, bounds and layout, then the points; one for LAZ into LAS or LAZ), every
// attribute carried as far as the target holds it. Between files of one format the header, its
// records and the encoding stay (LAS: version, point format, scale, offset, VLRs and EVLRs).
#include "io/format.hpp"
#include "io/las.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"

#include <lsproj/errors.hpp>

#include <algorithm>

namespace lsproj {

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
FileSummary scan_for_translate(const std::string& input, const std::string& output, const JobContext& job) {
  if (io::format_of(input) == io::Format::laz && is_las(output)) {
    const auto source = io::open_source(input, job.read_options());
    FileSummary s;
    s.schema = source->schema();
    s.layout = source->layout();
    s.points = io::las_point_count(std::get<io::LasLayout>(s.layout));
    return s;
  }
  return summarize_file(input, job);
}

}  // namespace

JobReport translate_file(const std::string& input, const std::string& output, const JobOptions& options) {
  const JobContext job(options);
  JobRecord record("translate", options.report);
  StageTimer timer;
  const FileSummary s = timer.time("scan", [&] { return scan_for_translate(input, output, job); });
  auto sink = io::open_sink(output, s.schema, s.points, s.layout, s.bounds);
  const std::vector<std::string> dropped = sink->dropped();
  timer.time("write", [&] {
    auto source = io::open_source(input, job.read_options());
    Cloud chunk = source->schema();
    std::uint64_t written = 0;
    const auto progress = job.progress("writing");
    while (source->read(chunk, job.chunk()) > 0) {
      job.check_cancel();
      if (written + chunk.size() > s.points) break;
      sink->write(chunk);
      written += chunk.size();
      if (progress) progress(written, s.points);
    }
    if (written != s.points || chunk.size() != 0)
      throw InputError(input, "", "the file changed while it was being translated");
    sink->commit();
  });
  json kept = json::array(), lost = json::array();
  for (const auto& at : s.schema.attributes)
    (std::find(dropped.begin(), dropped.end(), at.name()) == dropped.end() ? kept : lost)
        .push_back(at.name());
  record["input"] = input;
  record["output"] = output;
  record["points"] = s.points;
  record["from"] = io::describe(s.layout);
  record["attributes_kept"] = kept;
  record["attributes_dropped"] = lost;
  record.finish(timer);
  return record.result();
}

}  // namespace lsproj
