// normals_file: oriented normals (spec §5.2); every input attribute kept, nx ny nz added (float32)
// or overwritten where the input has them.
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"
#include "ops/normals.hpp"

#include <lsproj/errors.hpp>

#include <array>

namespace lsproj {

namespace {

const char* name_of(NormalMethod m) {
  return m == NormalMethod::fit ? "fit" : m == NormalMethod::pca ? "pca" : "projection";
}

// The columns nx, ny, nz of the cloud, added as float32 where it has none.
std::array<std::size_t, 3> normal_columns(Cloud& cloud) {
  std::array<std::size_t, 3> column{};
  for (int k = 0; k < 3; ++k) {
    const std::string name = std::string("n") + "xyz"[k];
    column[k] = cloud.find(name) ? static_cast<std::size_t>(cloud.find(name) - cloud.attributes.data())
                                 : cloud.add_attribute(name, ScalarType::f32);
  }
  return column;
}

}  // namespace

JobReport normals_file(const std::string& input, const std::string& output, const Params& params,
                       const NormalOptions& options, const JobOptions& job_options) {
  require_valid(params);
  if (options.neighbours < 2 || options.neighbours > 1000)
    throw UsageError("--neighbours expects an integer in [2, 1000]");
  if (io::format_of(output) == io::Format::las)
    throw UsageError("LAS point records have no normal fields: write .ply, .xyz or .csv");
  const JobContext job(job_options);
  JobRecord record("normals", job_options.report);
  StageTimer timer;
  auto loaded = timer.time("read", [&] { return load_nonempty(input, job); });
  Cloud& cloud = loaded.cloud;
  const auto column = normal_columns(cloud);
  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, cloud.bounds());
  Prepared prep = prepare(cloud, params, job, timer);
  FastCounters fast;
  NormalStats stats;
  const auto normals = timer.time("project", [&] {
    return estimate_normals(cloud.view(), prep.params, options, job.run(), prep.index_or_null(), &stats,
                            &fast);
  });
  prep.index.reset();
  job.check_cancel();
  for (std::size_t i = 0; i < cloud.size(); ++i)
    for (int k = 0; k < 3; ++k) cloud.attributes[column[k]].set(i, normals[i][k]);
  timer.time("write", [&] { io::write_chunks(*sink, cloud, job.chunk()); });

  const double seconds = timer["project"];
  record["input"] = input;
  record["output"] = output;
  record.set_prepared(job, prep.params, prep.estimated_bytes);
  record["method"] = name_of(options.method);
  record["orient"] = options.orient == Orientation::mst ? "mst" : "none";
  record["neighbours"] = options.neighbours;
  record["points"] = cloud.size();
  record["normals"] = {
      {"from_fit", stats.from_fit},     {"from_projection", stats.from_projection},
      {"from_pca", stats.from_pca},     {"flipped", stats.flipped},
      {"components", stats.components}, {"points_per_second", seconds > 0 ? cloud.size() / seconds : 0.0}};
  record.finish(timer);
  return record.result();
}

}  // namespace lsproj
