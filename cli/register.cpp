// lsproj register --source A --target B -o T.txt: ICP of the source onto the target with LSP (or
// closest-point) pairs (spec §5.5); writes the 4 x 4 transform.
#include "cli/command.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>

namespace lsproj::cli {

namespace {

RegisterFileOptions icp_options_from(const Args& a) {
  RegisterFileOptions options;
  IcpOptions& o = options.icp;
  const std::string pairing = value(a, "--pairing").value_or("lsp");
  if (pairing == "closest")
    o.pairing = Correspondence::closest_point;
  else if (pairing != "lsp")
    throw UsageError("unknown --pairing '" + pairing + "' (known: lsp, closest)");
  const std::size_t iters = count(a, "--icp-iters", static_cast<std::size_t>(o.max_iters));
  if (iters < 1 || iters > 100000) throw UsageError("--icp-iters expects an integer in [1, 100000]");
  o.max_iters = static_cast<int>(iters);
  options.initial_transform = value(a, "--init").value_or("");
  return options;
}

int run_register(const Args& a) {
  const Common c = common_from(a);
  const std::string output = required(a, "-o");
  const auto r = report_of(register_files(required(a, "--source"), required(a, "--target"), output, c.params,
                                          icp_options_from(a), c.job));
  std::ifstream written(output);  // the transform as written, on stdout too
  std::cout << written.rdbuf();
  std::printf("rms %.9g after %d iterations (%s)\n", r["rms"].get<double>(), r["iterations"].get<int>(),
              r["converged"].get<bool>() ? "converged" : "iteration limit");
  return 0;
}

}  // namespace

Command add_register(CLI::App& app) {
  Command c;
  c.app =
      app.add_subcommand("register", "Rigid registration of one cloud onto another by ICP with LSP pairs");
  value_option(c, "--source", "A", "the cloud that moves")->required();
  value_option(c, "--target", "B", "the cloud it is registered onto")->required();
  value_option(c, "-o,--output", "T.txt", "the 4 x 4 transform taking the source onto the target")
      ->required();
  value_option(c, "--pairing", "lsp|closest",
               "pairs: LSP projections onto the target (default) or closest points");
  value_option(c, "--init", "T.txt", "start from this 4 x 4 transform (default: the identity)");
  value_option(c, "--icp-iters", "N", "ICP iteration limit (default 60)");
  add_projection_options(c);
  add_run_options(c);
  c.run = run_register;
  return c;
}

}  // namespace lsproj::cli
