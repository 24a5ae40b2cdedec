// lsproj normals INPUT -o OUTPUT: lsproj::normals_file (<lsproj/jobs.hpp>), oriented normals (spec
// §5.2) added to every point.
#include "cli/command.hpp"

#include <cstdio>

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

int run_normals(const Args& a) {
  const Common c = common_from(a);
  const NormalOptions options = normal_options_from(a);
  const auto r = report_of(normals_file(a.positional.at(0), required(a, "-o"), c.params, options, c.job));
  if (!c.quiet) {
    const auto& n = r["normals"];
    std::fprintf(
        stderr,
        "normals: %zu points, h = %.6g, %zu from the fitted surface, %zu from the projection, %zu by "
        "PCA, %zu flipped, %zu components, %.0f points/s\n",
        r["points"].get<std::size_t>(), r["params"]["h"].get<double>(), n["from_fit"].get<std::size_t>(),
        n["from_projection"].get<std::size_t>(), n["from_pca"].get<std::size_t>(),
        n["flipped"].get<std::size_t>(), n["components"].get<std::size_t>(),
        n["points_per_second"].get<double>());
  }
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
