// lsproj project --cloud CLOUD --queries QUERIES -o OUT: each query's projection onto the cloud
// (PointLSP, or DP along --direction) with its direction, t, passes, support and stop reason.
#include "cli/command.hpp"
#include "cli/report.hpp"
#include "engine/scheduler.hpp"

namespace lsproj::cli {

namespace {

std::optional<Vec3> direction_from(const Args& a) {
  const auto v = numbers_of(a, "--direction", 3, "X,Y,Z");
  if (!v) return std::nullopt;
  const Vec3 n((*v)[0], (*v)[1], (*v)[2]);
  if (!(n.norm() > 0)) throw UsageError("--direction must be non-zero");
  return n;
}

Cloud projection_cloud(const std::vector<Projection>& results) {
  Cloud out;
  const std::size_t nx = out.add_attribute("nx", ScalarType::f64),
                    ny = out.add_attribute("ny", ScalarType::f64),
                    nz = out.add_attribute("nz", ScalarType::f64),
                    t = out.add_attribute("t", ScalarType::f64),
                    it = out.add_attribute("iterations", ScalarType::u32),
                    sup = out.add_attribute("support", ScalarType::u32),
                    stop = out.add_attribute("stop", ScalarType::u8);
  out.resize(results.size());
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    out.x[i] = r.point.x();
    out.y[i] = r.point.y();
    out.z[i] = r.point.z();
    out.attributes[nx].set(i, r.direction.x());
    out.attributes[ny].set(i, r.direction.y());
    out.attributes[nz].set(i, r.direction.z());
    out.attributes[t].set(i, r.t);
    out.attributes[it].set(i, r.iterations);
    out.attributes[sup].set(i, static_cast<double>(r.support));
    out.attributes[stop].set(i, static_cast<double>(r.stop));
  }
  return out;
}

int run_project(const Args& a) {
  const Common c = common_from(a);
  const auto direction = direction_from(a);
  const std::string cloud_path = required(a, "--cloud"), query_path = required(a, "--queries"),
                    output = required(a, "-o");
  RunReport report("project", c.report);
  StageTimer timer;
  const auto [cloud, queries] = timer.time("read", [&] {
    auto cl = load_nonempty(cloud_path, c.chunk);
    auto qs = io::read_cloud(query_path, c.chunk);
    return std::pair(std::move(cl), std::move(qs));
  });
  const Cloud schema = projection_cloud({});
  auto sink = io::open_sink(output, schema, queries.cloud.size(), io::Layout{}, {});
  const Prepared prep = prepare(cloud.cloud, c, timer, queries.cloud.size());
  FastCounters fast;
  const auto results = timer.time("project", [&] {
    return project_queries(cloud.cloud.view(), queries.cloud.view(), prep.params, direction, c.run,
                           prep.index_or_null(), &fast);
  });
  timer.time("write", [&] {
    sink->write(projection_cloud(results));
    sink->commit();
  });

  report["cloud"] = cloud_path;
  report["queries"] = query_path;
  report["output"] = output;
  report["mode"] = direction ? "dp" : "lsp";
  if (direction) report["direction"] = {direction->x(), direction->y(), direction->z()};
  report.set_prepared(c, prep);
  report["points"] = cloud.cloud.size();
  report.set_projection(summarize(results), timer["project"], c.exact, fast);
  report.finish(timer);
  print_summary(c, report.doc());
  return 0;
}

}  // namespace

Command add_project(CLI::App& app) {
  Command c;
  c.app =
      app.add_subcommand("project", "Project query points onto a cloud (PointLSP, or DP along a direction)");
  value_option(c, "--cloud", "CLOUD", "the cloud projected onto")->required();
  value_option(c, "--queries", "QUERIES", "the points to project")->required();
  value_option(c, "-o,--output", "OUT",
               "one point per query: p*, nx ny nz, t, iterations, support, stop (0 converged, 1 max-iters, 2 "
               "min-support)")
      ->required();
  value_option(c, "--direction", "X,Y,Z", "directed projection along this vector (default: PointLSP)");
  add_projection_options(c);
  add_run_options(c);
  c.run = run_project;
  return c;
}

}  // namespace lsproj::cli
