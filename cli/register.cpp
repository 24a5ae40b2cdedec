// lsproj register --source A --target B -o T.txt: ICP of the source onto the target with LSP (or
// closest-point) pairs (spec §5.5); writes the 4 x 4 transform.
#include "ops/register.hpp"
#include "cli/command.hpp"
#include "io/transform.hpp"
#include "ops/jobs/context.hpp"
#include "ops/jobs/report.hpp"
#include "ops/jobs/stages.hpp"

#include <cstdio>

namespace lsproj::cli {

namespace {

IcpOptions icp_options_from(const Args& a) {
  IcpOptions o;
  const std::string pairing = value(a, "--pairing").value_or("lsp");
  if (pairing == "closest")
    o.pairing = Correspondence::closest_point;
  else if (pairing != "lsp")
    throw UsageError("unknown --pairing '" + pairing + "' (known: lsp, closest)");
  const std::size_t iters = count(a, "--icp-iters", static_cast<std::size_t>(o.max_iters));
  if (iters < 1 || iters > 100000) throw UsageError("--icp-iters expects an integer in [1, 100000]");
  o.max_iters = static_cast<int>(iters);
  if (auto init = value(a, "--init")) o.initial = io::read_transform(*init);
  return o;
}

int run_register(const Args& a) {
  const Common c = common_from(a);
  const std::string source_path = required(a, "--source"), target_path = required(a, "--target"),
                    output = required(a, "-o");
  const IcpOptions o = icp_options_from(a);
  const JobContext job(c.job);
  JobRecord report("register", c.job.report);
  io::AtomicFile out(output);  // fails before the work when the output cannot be written
  StageTimer timer;
  const auto [source, target] = timer.time("read", [&] {
    auto s = load_nonempty(source_path, job);
    auto t = load_nonempty(target_path, job);
    return std::pair(std::move(s), std::move(t));
  });
  const Prepared prep = prepare(target.cloud, c.params, job, timer);
  const IcpResult r = timer.time("project", [&] {
    return register_icp(source.cloud.view(), target.cloud.view(), prep.params, o, job.run(),
                        prep.index_or_null());
  });
  out.write(io::format_transform(r.transform));
  out.commit();
  std::fputs(io::format_transform(r.transform).c_str(), stdout);
  std::printf("rms %.9g after %d iterations (%s)\n", r.rms, r.iterations,
              r.converged ? "converged" : "iteration limit");

  report["source"] = source_path;
  report["target"] = target_path;
  report["output"] = output;
  report["pairing"] = o.pairing == Correspondence::lsp ? "lsp" : "closest";
  report.set_prepared(job, prep.params, prep.estimated_bytes);
  report["points"] = {{"source", source.cloud.size()}, {"target", target.cloud.size()}};
  json rows = json::array();
  for (int i = 0; i < 4; ++i)
    rows.push_back({r.transform(i, 0), r.transform(i, 1), r.transform(i, 2), r.transform(i, 3)});
  report["transform"] = rows;
  report["rms"] = r.rms;
  report["iterations"] = r.iterations;
  report["converged"] = r.converged;
  report["rms_history"] = r.rms_history;
  report.finish(timer);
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
