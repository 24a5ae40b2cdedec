// The cluster jobs (ops/plan.hpp): plan_job builds the shared part of a job in one streaming pass
// (the index, the parameters and the parts), run_plan_part runs one part, merge_plan writes what one
// process would have.
#include "engine/out_of_core/temp_storage.hpp"
#include "engine/scheduler.hpp"
#include "ops/jobs/jobs.hpp"
#include "ops/jobs/stages.hpp"
#include "ops/plan.hpp"
#include "ops/project_out_of_core.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/errors.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace lsproj {

namespace {

// Every point of a file into a spill.
void spill_file(const std::string& path, PointSpill& spill, const JobContext& job) {
  auto source = io::open_source(path, job.read_options());
  Cloud chunk = source->schema();
  const auto progress = job.progress("reading");
  while (source->read(chunk, job.chunk()) > 0) {
    job.check_cancel();
    spill.add(chunk.view());
    if (progress) progress(spill.size(), 0);
  }
  spill.finish();
}

// A projection plan: its queries read, sorted by subtree into the plan and balanced into parts.
void plan_projection(Plan& plan, const std::string& queries, const PointSpill& spill,
                     const SpatialIndex& index, std::size_t subtree_points, std::size_t parts,
                     const JobContext& job, StageTimer& timer) {
  plan.queries_input = std::filesystem::absolute(queries).string();
  QuerySpill query_spill(plan.dir);
  timer.time("read", [&] {
    auto source = io::open_source(queries);
    Cloud chunk = source->schema();
    while (source->read(chunk, job.chunk()) > 0) {
      job.check_cancel();
      query_spill.add(chunk.view());
    }
    query_spill.finish();
  });
  plan.queries = query_spill.size();
  const SortedQueries sorted =
      timer.time("sort", [&] { return sort_by_subtree(query_spill, index, subtree_points, plan.dir); });
  const auto records = sorted.view();
  timer.time("balance", [&] {
    plan.parts = balance_parts(
        spill.columns(), index, sorted.blocks,
        [&](std::uint64_t k) { return Vec3(records[k].p[0], records[k].p[1], records[k].p[2]); }, plan.params,
        plan.direction, job.run(), parts,
        [&] {
          spill.release_pages();
          sorted.records.release();
        });
  });
  timer.time("write", [&] { write_plan(plan, spill, index, &sorted); });
}

// A thinning plan's output: the moved points put back into input order, the rest of each point and
// the header from the input read again, as thin writes them.
void merge_thinned(const Plan& plan, const std::string& output, const JobContext& job, StageTimer& timer) {
  std::error_code ec;
  if (std::filesystem::file_size(plan.input, ec) != plan.input_bytes || ec)
    throw InputError(plan.input, "", "the plan's input is missing or has changed since it was planned");
  MappedBuffer moved = timer.time("gather", [&] { return gather_parts(plan); });
  // The output's header and layout come from the input read to its end (a LAS file's EVLRs follow
  // its points), as thin has them.
  const FileSummary head = timer.time("read", [&] { return summarize_file(plan.input, job); });
  if (head.points != plan.points)
    throw InputError(plan.input, "", "the input no longer holds the plan's points");
  timer.time("write", [&] {
    const SpatialIndex index = SpatialIndex::open(plan.dir);
    const OutOfCorePlan budget = plan_out_of_core(plan.points, job.memory_budget(), job.threads());
    MovedInInputOrder points(index, moved, budget.emit_points ? budget : OutOfCorePlan{1, 1 << 20}, plan.dir);
    auto sink = io::open_sink(output, head.schema, plan.points, head.layout, head.bounds);
    write_thinned(plan.input, *sink, plan.points, points, job);
  });
}

// A projection plan's output: every part's results put back into query order.
void merge_projections(const Plan& plan, const std::string& output, const JobContext& job,
                       StageTimer& timer) {
  const OutOfCorePlan budget =
      plan_out_of_core(plan.points, job.memory_budget(), job.threads(), kEmitProjectionBytes);
  auto sink = io::open_sink(output, projection_cloud({}), plan.queries, io::Layout{}, {});
  InputOrder results(plan.queries, sizeof(ProjectionRecord),
                     budget.emit_points ? budget.emit_points : 1 << 20, plan.dir);
  timer.time("gather", [&] { gather_projections(plan, results); });
  timer.time("write", [&] { write_projections(*sink, results, job); });
}

json part_rows(const Plan& plan) {
  json rows = json::array();
  for (const PlanPart& p : plan.parts)
    rows.push_back(
        {{"part", p.part}, {"points", p.points}, {"subtrees", p.subtrees.size()}, {"cost", p.cost}});
  return rows;
}

}  // namespace

JobReport plan_job(const std::string& input, const std::string& dir, std::size_t parts, const Params& params,
                   const JobOptions& options, const std::string& queries,
                   const std::optional<Vec3>& direction) {
  require_valid(params);
  if (parts == 0) throw UsageError("--parts must be at least 1");
  if (direction && queries.empty()) throw UsageError("--direction is for a projection plan (with --queries)");
  if (direction && !(direction->norm() > 0)) throw UsageError("--direction must be non-zero");
  const JobContext job(options);
  JobRecord record("plan", options.report);
  StageTimer timer;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir, "cannot create the plan directory: " + ec.message());
  PointSpill spill(dir);
  timer.time("read", [&] { spill_file(input, spill, job); });
  const std::size_t n = spill.size();
  if (n == 0) throw InputError(input, "", "the cloud has no points");
  const OutOfCorePlan budget = out_of_core_plan(n, job);
  // Subtrees small enough that the parts can be balanced: at least 8 a part.
  const std::size_t subtree_points =
      std::max<std::size_t>(1, std::min(budget.subtree_points, n / (8 * parts)));
  const SpilledIndex built = index_spill(spill, subtree_points, params, job, timer);
  const SpatialIndex& index = built.index;
  Plan plan;
  plan.dir = dir;
  plan.input = std::filesystem::absolute(input).string();
  plan.input_bytes = std::filesystem::file_size(input);
  plan.scan = options.scan;
  plan.points = n;
  plan.params = built.params;
  plan.direction = direction;
  if (!queries.empty()) {
    plan_projection(plan, queries, spill, index, subtree_points, parts, job, timer);
  } else {
    const CloudView points = index.points();
    timer.time("balance", [&] {
      plan.parts = balance_parts(
          spill.columns(), index, point_blocks(index, subtree_points),
          [&](std::uint64_t k) { return points.point(k); }, plan.params, std::nullopt, job.run(), parts,
          [&] { spill.release_pages(); });
    });
    timer.time("write", [&] { write_plan(plan, spill, index); });
  }
  const Plan written = read_plan(dir);
  record["input"] = input;
  record["plan"] = dir;
  record["plan_id"] = written.id;
  record["points"] = n;
  record["job"] = written.projects() ? "project" : "thin";
  if (written.projects()) record["queries"] = written.queries;
  record["parts"] = part_rows(written);
  record.set_prepared(job, written.params, 0);
  record.finish(timer);
  return record.result();
}

std::size_t part_from_environment(const std::string& command) {
  if (const char* task = std::getenv("SLURM_ARRAY_TASK_ID")) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(task, &end, 10);
    if (*task == '\0' || *end != '\0')
      throw UsageError("SLURM_ARRAY_TASK_ID is not a part number: '" + std::string(task) + "'");
    return static_cast<std::size_t>(v);
  }
  throw UsageError(command + " --plan needs --part I (or SLURM_ARRAY_TASK_ID in a Slurm array job)");
}

void part_job(const std::string& dir, std::size_t part, std::optional<bool> projects, const JobContext& job,
              JobRecord& record, StageTimer& timer) {
  const Plan plan = timer.time("read", [&] { return read_plan(dir); });
  if (projects && plan.projects() != *projects)
    throw UsageError(plan.dir + " plans a " + (plan.projects() ? "projection" : "thinning") +
                     " job: run lsproj " + (plan.projects() ? "project" : "thin") + " --plan " + plan.dir +
                     " --part I");
  record["command"] = plan.projects() ? "project" : "thin";
  FastCounters fast;
  FarReads far;
  const RunStats stats = timer.time("project", [&] { return run_part(plan, part, job.run(), &fast, &far); });
  record["plan"] = plan.dir;
  record["plan_id"] = plan.id;
  record["part"] = part;
  record["parts"] = plan.parts.size();
  record["points"] = plan.parts[part].points;
  record.set_threads(job);
  record["far_pages_read"] = far.pages;
  record.set_projection(stats, timer["project"], false, fast);
}

JobReport run_plan_part(const std::string& dir, std::optional<std::size_t> part, const JobOptions& options) {
  const JobContext job(options);
  JobRecord record("part", options.report);
  StageTimer timer;
  if (!part) {
    part = part_from_environment("run_plan_part");
    record["part_from"] = "SLURM_ARRAY_TASK_ID";
  }
  part_job(dir, *part, std::nullopt, job, record, timer);
  record.finish(timer);
  return record.result();
}

JobReport merge_plan(const std::string& dir, const std::string& output, const JobOptions& options) {
  const Plan plan = read_plan(dir);
  JobOptions with_scan = options;  // the input is read as the plan read it
  with_scan.scan = plan.scan;
  const JobContext job(with_scan);
  JobRecord record("merge", options.report);
  StageTimer timer;
  if (plan.projects())
    merge_projections(plan, output, job, timer);
  else
    merge_thinned(plan, output, job, timer);
  record["plan"] = dir;
  record["plan_id"] = plan.id;
  record["output"] = output;
  record["points"] = plan.points;
  if (plan.projects()) record["queries"] = plan.queries;
  json rows = json::array();
  double slowest = 0.0, sum = 0.0;
  for (const PlanPart& p : plan.parts) {
    const nlohmann::json r = nlohmann::json::parse(std::ifstream(part_report_path(plan, p.part)));
    const double s = r.at("seconds").get<double>();
    rows.push_back({{"part", p.part}, {"points", p.points}, {"cost", p.cost}, {"seconds", s}});
    slowest = std::max(slowest, s);
    sum += s;
  }
  record["parts"] = rows;
  record["load_balance"] = {
      {"slowest_seconds", slowest},
      {"mean_seconds", sum / static_cast<double>(plan.parts.size())},
      {"slowest_over_mean", sum > 0 ? slowest * static_cast<double>(plan.parts.size()) / sum : 0.0}};
  record.finish(timer);
  return record.result();
}

}  // namespace lsproj
