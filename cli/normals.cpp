// lsproj normals INPUT -o OUTPUT: lsproj::normals_file (<lsproj/jobs.hpp>), oriented normals (spec
// §5.2) added to every point.
#include "cli/command.hpp"

#include <cstdio>
#include <memory>

namespace lsproj::cli {

namespace {

struct NormalsArgs {
  std::string input, output;
  std::string method = "fit", orient = "mst";
  std::size_t neighbours = NormalOptions{}.neighbours;
  ProjectionArgs projection;
  RunArgs run;
  NormalOptions options() const {
    NormalOptions o;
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
    o.neighbours = neighbours;
    return o;
  }
};

int run_normals(const NormalsArgs& a) {
  const Common c = common_from(a.projection, a.run);
  const auto r = report_of(normals_file(a.input, a.output, c.params, a.options(), c.job));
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
  auto a = std::make_shared<NormalsArgs>();
  Command c;
  c.app = app.add_subcommand("normals", "Oriented normals of a scan (nx ny nz added to every point)");
  c.app->add_option("INPUT", a->input, "the scan (.ply .xyz .txt .pts .csv .las .laz)")->required();
  c.app
      ->add_option("-o,--output", a->output,
                   "the scan with nx ny nz (.ply .xyz .csv: LAS has no normal fields)")
      ->type_name("OUTPUT")
      ->required();
  c.app
      ->add_option(
          "--method", a->method,
          "fit: the normal of the surface fitted to each point's final LSP working set, at p* (default; "
          "PCA where the fit kept the mean); pca: PCA of that working set; projection: the paper's "
          "direction p* - p, PCA only where p* = p")
      ->type_name("fit|pca|projection");
  c.app
      ->add_option("--orient", a->orient,
                   "propagate a consistent sign over the k-neighbour graph's MST (default mst)")
      ->type_name("mst|none");
  c.app
      ->add_option("--neighbours", a->neighbours,
                   "k of that graph, and the fewest points a PCA uses (default 10)")
      ->type_name("K")
      ->check(kCount);
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  c.run = [a] { return run_normals(*a); };
  return c;
}

}  // namespace lsproj::cli
