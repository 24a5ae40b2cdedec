// register_files: ICP of the source onto the target with LSP (or closest-point) pairs (spec §5.5);
// writes the 4 x 4 transform.
#include "io/transform.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"
#include "ops/register.hpp"

#include <lsproj/errors.hpp>

namespace lsproj {

JobReport register_files(const std::string& source_path, const std::string& target_path,
                         const std::string& output, const Params& params, const RegisterFileOptions& icp,
                         const JobOptions& options) {
  require_valid(params);
  IcpOptions o = icp.icp;
  if (o.max_iters < 1 || o.max_iters > 100000)
    throw UsageError("--icp-iters expects an integer in [1, 100000]");
  if (!icp.initial_transform.empty()) o.initial = io::read_transform(icp.initial_transform);
  const JobContext job(options);
  JobRecord report("register", options.report);
  io::AtomicFile out(output);  // fails before the work when the output cannot be written
  StageTimer timer;
  const auto inputs = timer.time("read", [&] {
    auto s = load_nonempty(source_path, job);
    auto t = load_nonempty(target_path, job);
    return std::pair(std::move(s), std::move(t));
  });
  // Named references, not a structured binding: lambdas below capture them (clang 14).
  const auto& source = inputs.first;
  const auto& target = inputs.second;
  const Prepared prep = prepare(target.cloud, params, job, timer);
  const IcpResult r = timer.time("project", [&] {
    return register_icp(source.cloud.view(), target.cloud.view(), prep.params, o, job.run(),
                        prep.index_or_null());
  });
  out.write(io::format_transform(r.transform));
  out.commit();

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
  return report.result();
}

}  // namespace lsproj
