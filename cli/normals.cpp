// lsproj normals INPUT -o OUTPUT: oriented normals (spec §5.2); every input attribute kept, nx ny nz
// added (float32) or overwritten where the input has them.
#include "ops/normals.hpp"
#include "cli/command.hpp"
#include "cli/report.hpp"

namespace lsproj::cli {

namespace {

NormalOptions normal_options_from(const Args& a) {
  NormalOptions o;
  const std::string orient = value(a, "--orient").value_or("mst"),
                    method = value(a, "--method").value_or("fit");
  if (orient == "none")
    o.orient = Orientation::none;
  else if (orient != "mst")
    throw UsageError("unknown --orient '" + orient + "' (known: none, mst)");
  if (method == "projection")
    o.method = NormalMethod::projection;
  else if (method == "pca")
    o.method = NormalMethod::pca;
  else if (method != "fit")
    throw UsageError("unknown --method '" + method + "' (known: fit, pca, projection)");
  o.neighbours = count(a, "--neighbours", o.neighbours);
  if (o.neighbours < 2 || o.neighbours > 1000)
    throw UsageError("--neighbours expects an integer in [2, 1000]");
  return o;
}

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

int run_normals(const Args& a) {
  const Common c = common_from(a);
  const NormalOptions options = normal_options_from(a);
  const std::string input = a.positional.at(0), output = required(a, "-o");
  if (io::format_of(output) == io::Format::las)
    throw UsageError("LAS point records have no normal fields: write .ply, .xyz or .csv");
  RunReport report("normals", c.report);
  StageTimer timer;
  auto loaded = timer.time("read", [&] { return load_nonempty(input, c.chunk); });
  Cloud& cloud = loaded.cloud;
  const auto column = normal_columns(cloud);
  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, cloud.bounds());
  Prepared prep = prepare(cloud, c, timer);
  FastCounters fast;
  NormalStats stats;
  const auto normals = timer.time("project", [&] {
    return estimate_normals(cloud.view(), prep.params, options, c.run, prep.index_or_null(), &stats, &fast);
  });
  prep.index.reset();
  for (std::size_t i = 0; i < cloud.size(); ++i)
    for (int k = 0; k < 3; ++k) cloud.attributes[column[k]].set(i, normals[i][k]);
  timer.time("write", [&] { io::write_chunks(*sink, cloud, c.chunk); });

  const double seconds = timer["project"];
  report["input"] = input;
  report["output"] = output;
  report.set_prepared(c, prep);
  report["method"] = name_of(options.method);
  report["orient"] = options.orient == Orientation::mst ? "mst" : "none";
  report["neighbours"] = options.neighbours;
  report["points"] = cloud.size();
  report["normals"] = {
      {"from_fit", stats.from_fit},     {"from_projection", stats.from_projection},
      {"from_pca", stats.from_pca},     {"flipped", stats.flipped},
      {"components", stats.components}, {"points_per_second", seconds > 0 ? cloud.size() / seconds : 0.0}};
  report.finish(timer);
  if (!c.quiet)
    std::fprintf(
        stderr,
        "normals: %zu points, h = %.6g, %zu from the fitted surface, %zu from the projection, %zu by PCA, "
        "%zu flipped, %zu components, %.0f points/s\n",
        cloud.size(), prep.params.h, stats.from_fit, stats.from_projection, stats.from_pca, stats.flipped,
        stats.components, report["normals"]["points_per_second"].get<double>());
  return 0;
}

}  // namespace

Command add_normals(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("normals", "Oriented normals of a scan (nx ny nz added to every point)");
  positional(c, "INPUT", "the scan (.ply .xyz .txt .pts .csv .las .laz)");
  value_option(c, "-o,--output", "OUTPUT",
               "the scan with nx ny nz (.ply .xyz .csv: LAS has no normal fields)")
      ->required();
  value_option(
      c, "--method", "fit|pca|projection",
      "fit: the normal of the surface fitted to each point's final LSP working set, at p* (default; PCA "
      "where the fit kept the mean); pca: PCA of that working set; projection: the paper's direction "
      "p* - p, PCA only where p* = p");
  value_option(c, "--orient", "mst|none",
               "propagate a consistent sign over the k-neighbour graph's MST (default mst)");
  value_option(c, "--neighbours", "K", "k of that graph, and the fewest points a PCA uses (default 10)");
  add_projection_options(c);
  add_run_options(c);
  c.run = run_normals;
  return c;
}

}  // namespace lsproj::cli
