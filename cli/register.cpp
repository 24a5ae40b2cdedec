// lsproj register --source A --target B -o T.txt: lsproj::register_files (<lsproj/jobs.hpp>), ICP of
// the source onto the target with LSP (or closest-point) pairs (spec §5.5); the 4 x 4 transform.
#include "cli/command.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

namespace lsproj::cli {

namespace {

struct RegisterArgs {
  std::string source, target, output, pairing = "lsp";
  RegisterFileOptions options;
  ProjectionArgs projection;
  RunArgs run;
};

int run_register(const RegisterArgs& a) {
  const Common c = common_from(a.projection, a.run);
  RegisterFileOptions o = a.options;
  if (a.pairing == "closest")
    o.icp.pairing = Correspondence::closest_point;
  else if (a.pairing != "lsp")
    throw UsageError("unknown --pairing '" + a.pairing + "' (known: lsp, closest)");
  const auto r = report_of(register_files(a.source, a.target, a.output, c.params, o, c.job));
  std::ifstream written(a.output);  // the transform as written, on stdout too
  std::cout << written.rdbuf();
  std::printf("rms %.9g after %d iterations (%s)\n", r["rms"].get<double>(), r["iterations"].get<int>(),
              r["converged"].get<bool>() ? "converged" : "iteration limit");
  return 0;
}

}  // namespace

Command add_register(CLI::App& app) {
  auto a = std::make_shared<RegisterArgs>();
  Command c;
  c.app =
      app.add_subcommand("register", "Rigid registration of one cloud onto another by ICP with LSP pairs");
  c.app->add_option("--source", a->source, "the cloud that moves")->type_name("A")->required();
  c.app->add_option("--target", a->target, "the cloud it is registered onto")->type_name("B")->required();
  c.app->add_option("-o,--output", a->output, "the 4 x 4 transform taking the source onto the target")
      ->type_name("T.txt")
      ->required();
  c.app
      ->add_option("--pairing", a->pairing,
                   "pairs: LSP projections onto the target (default) or closest points")
      ->type_name("lsp|closest");
  c.app
      ->add_option("--init", a->options.initial_transform,
                   "start from this 4 x 4 transform (default: the identity)")
      ->type_name("T.txt");
  c.app->add_option("--icp-iters", a->options.icp.max_iters, "ICP iteration limit (default 60)")
      ->type_name("N")
      ->check(kCount);
  add_projection_options(*c.app, a->projection);
  add_run_options(*c.app, a->run);
  add_scan_option(*c.app, a->run);
  c.run = [a] { return run_register(*a); };
  return c;
}

}  // namespace lsproj::cli
