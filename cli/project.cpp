// lsproj project --cloud CLOUD --queries QUERIES -o OUT: each query's projection onto the cloud
// (PointLSP, or DP along --direction) with its direction, t, passes, support and stop reason.
#include "cli/command.hpp"
#include "cli/report.hpp"
#include "engine/auto_params.hpp"
#include "engine/memory.hpp"
#include "engine/scheduler.hpp"
#include "ops/project_out_of_core.hpp"

#include <tbb/task_arena.h>

namespace lsproj::cli {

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

namespace {

// The cloud and the queries as read: both in memory while the in-memory job fits the budget, else
// the cloud spilled (engine/out_of_core_index.hpp) and the queries too.
struct ProjectInput {
  ReadInput cloud;
  Cloud queries;  // in memory
  std::unique_ptr<QuerySpill> spilled;
  bool out_of_core() const { return spilled != nullptr; }
  std::size_t query_count() const { return spilled ? spilled->size() : queries.size(); }
};

ProjectInput read_project_input(const std::string& cloud_path, const std::string& query_path, const Common& c,
                                const std::string& temp_dir) {
  ProjectInput in;
  in.cloud =
      read_within_budget(cloud_path, c, temp_dir, [&](std::size_t points, std::size_t attribute_bytes) {
        return estimated_job_bytes(points, attribute_bytes) <= c.memory_budget;
      });
  const std::size_t cloud_attribute_bytes = attribute_bytes_of(in.cloud.loaded.cloud);  // the schema's
  auto source = io::open_source(query_path);
  Cloud chunk = source->schema();
  const auto progress = progress_line(c, "reading queries");
  const auto spill_queries = [&] {
    in.spilled = std::make_unique<QuerySpill>(temp_dir);
    in.spilled->add(in.queries.view());
    in.queries = Cloud();
  };
  if (in.cloud.spill) spill_queries();
  while (source->read(chunk, c.chunk) > 0) {
    if (in.spilled) {
      in.spilled->add(chunk.view());
    } else {
      for (std::size_t k = 0; k < chunk.size(); ++k)
        in.queries.push_point(chunk.x[k], chunk.y[k], chunk.z[k]);
      if (may_go_out_of_core(c) &&
          estimated_job_bytes(in.cloud.size(), cloud_attribute_bytes, in.queries.size()) > c.memory_budget) {
        in.cloud.spill_loaded(temp_dir);
        in.cloud.spill->finish();
        spill_queries();
      }
    }
    if (progress) progress(in.query_count(), 0);
  }
  if (in.spilled) in.spilled->finish();
  if (progress && in.query_count() > 0) progress(in.query_count(), in.query_count());
  return in;
}

void project_in_memory(const Cloud& cloud, const Cloud& queries, const std::optional<Vec3>& direction,
                       io::ChunkSink& sink, const Common& c, RunReport& report, StageTimer& timer) {
  const Prepared prep = prepare(cloud, c, timer, queries.size());
  FastCounters fast;
  const auto results = timer.time("project", [&] {
    return project_queries(cloud.view(), queries.view(), prep.params, direction, c.run, prep.index_or_null(),
                           &fast);
  });
  timer.time("write", [&] {
    sink.write(projection_cloud(results));
    sink.commit();
  });
  report.set_prepared(c, prep);
  report["points"] = cloud.size();
  report.set_projection(summarize(results), timer["project"], c.exact, fast);
}

// The out-of-core job: the index built from the cloud's spill, the queries sorted by the subtree
// they fall in and projected in that order, the results put back into query order and written.
void project_out_of_core(ProjectInput& in, const std::optional<Vec3>& direction, io::ChunkSink& sink,
                         const Common& c, const std::string& temp_dir, RunReport& report, StageTimer& timer) {
  PointSpill& spill = *in.cloud.spill;
  const std::size_t n = spill.size(), m = in.spilled->size();
  const int threads = thread_count(c.run);
  const OutOfCorePlan plan = out_of_core_plan(n, c, kEmitProjectionBytes);
  const SpilledIndex built = index_spill(spill, plan.subtree_points, c, timer);
  const SpatialIndex& index = built.index;
  Prepared prep;
  prep.params = built.params;
  const SortedQueries sorted =
      timer.time("sort", [&] { return sort_by_subtree(*in.spilled, index, plan.subtree_points, temp_dir); });
  InputOrder results(m, sizeof(ProjectionRecord), plan.emit_points, temp_dir);
  FastCounters fast;
  FarReads far;
  // A piece's queries and results (128 B each) within a quarter of the subtree's share.
  const std::size_t piece = std::max<std::size_t>(1, std::min(kProjectPiece, plan.subtree_points / 4));
  const RunStats stats = timer.time("project", [&] {
    return project_sorted(
        spill.columns(), index, sorted.view(), sorted.blocks, 0, m, piece, prep.params, direction, c.run,
        &fast, &far,
        [&] {
          spill.release_pages();
          sorted.records.release();
        },
        [&](std::uint32_t id, const ProjectionRecord& r) { results.put(id, &r); });
  });
  results.finish();
  timer.time("write", [&] { write_projections(sink, results, c.chunk); });
  prep.estimated_bytes = planned_out_of_core_bytes(plan, n, threads);
  report.set_prepared(c, prep);
  report["points"] = n;
  report.set_projection(stats, timer["project"], c.exact, fast);
  report.set_out_of_core(built.build, plan, temp_dir, far);
}

int run_project(const Args& a) {
  const Common c = common_from(a);
  if (a.has("--plan")) {
    RunReport report("project", c.report);
    StageTimer timer;
    run_planned_part(a, c, "project", report, timer);
    report.finish(timer);
    print_summary(c, report.doc());
    return 0;
  }
  const auto direction = direction_from(a);
  const std::string cloud_path = required(a, "--cloud"), query_path = required(a, "--queries"),
                    output = required(a, "-o"), temp_dir = temp_dir_for(c.temp_dir, output);
  RunReport report("project", c.report);
  StageTimer timer;
  ProjectInput in =
      timer.time("read", [&] { return read_project_input(cloud_path, query_path, c, temp_dir); });
  auto sink = io::open_sink(output, projection_cloud({}), in.query_count(), io::Layout{}, {});
  report["cloud"] = cloud_path;
  report["queries"] = query_path;
  report["output"] = output;
  report["mode"] = direction ? "dp" : "lsp";
  if (direction) report["direction"] = {direction->x(), direction->y(), direction->z()};
  if (in.out_of_core())
    project_out_of_core(in, direction, *sink, c, temp_dir, report, timer);
  else
    project_in_memory(in.cloud.loaded.cloud, in.queries, direction, *sink, c, report, timer);
  report.finish(timer);
  print_summary(c, report.doc());
  return 0;
}

}  // namespace

void write_projections(io::ChunkSink& sink, InputOrder& results, std::size_t chunk) {
  std::vector<Projection> rows;
  for (std::size_t first = 0; first < results.size(); first += chunk) {
    const std::size_t n = std::min(chunk, results.size() - first);
    rows.resize(n);
    for (std::size_t k = 0; k < n; ++k)
      rows[k] = from_record(*static_cast<const ProjectionRecord*>(results.at(first + k)));
    sink.write(projection_cloud(rows));
  }
  sink.commit();
}

Command add_project(CLI::App& app) {
  Command c;
  c.app =
      app.add_subcommand("project", "Project query points onto a cloud (PointLSP, or DP along a direction)");
  value_option(c, "--cloud", "CLOUD", "the cloud projected onto (required but with --plan)");
  value_option(c, "--queries", "QUERIES", "the points to project (required but with --plan)");
  value_option(c, "-o,--output", "OUT",
               "one point per query: p*, nx ny nz, t, iterations, support, stop (0 converged, 1 max-iters, 2 "
               "min-support); required but with --plan");
  value_option(c, "--direction", "X,Y,Z", "directed projection along this vector (default: PointLSP)");
  add_projection_options(c);
  add_run_options(c);
  add_out_of_core_options(c, "'lsproj plan --queries' (no --cloud, --queries, -o)");
  c.run = run_project;
  return c;
}

}  // namespace lsproj::cli
