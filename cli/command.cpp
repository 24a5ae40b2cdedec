#include "cli/command.hpp"

#include <lsproj/errors.hpp>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

namespace lsproj::cli {

namespace {

CLI::Validator integer_at_least(double least, const std::string& what) {
  return CLI::Validator(
      [least, what](std::string& text) -> std::string {
        const auto v = parse_number(text);
        if (!v || *v < least || *v != std::floor(*v) || *v > 1e15)
          return "expects " + what + ", got '" + text + "'";
        return {};
      },
      "", what);
}

}  // namespace

const CLI::Validator kFinite(
    [](std::string& text) -> std::string {
      const auto v = parse_number(text);
      return v && std::isfinite(*v) ? std::string() : "expects a number, got '" + text + "'";
    },
    "", "finite");
const CLI::Validator kCount = integer_at_least(0, "a non-negative integer");
const CLI::Validator kPositive = integer_at_least(1, "an integer >= 1");

void add_projection_options(CLI::App& app, ProjectionArgs& p) {
  const auto option = [&](auto& member, std::string_view name) {
    const ParamDoc& d = param_doc(name);
    return app.add_option(d.spelled(Spelling::cli), member, std::string(d.help))
        ->type_name(std::string(d.value))
        ->group("Projection");
  };
  option(p.fit, "fit");
  option(p.fit_scales, "fit-scales")->check(kCount);
  option(p.normal_weights, "normal-weights");
  option(p.scale, "scale");
  option(p.scale_factor, "scale-factor")->check(kFinite);
  option(p.eps, "eps")->check(kFinite);
  option(p.max_iters, "max-iters")->check(kPositive);
  option(p.min_support, "min-support")->check(kCount);
  option(p.preset, "preset");
}

void add_run_options(CLI::App& app, RunArgs& r) {
  const std::string group = "Run";
  app.add_option(
         "--threads", r.threads,
         "worker threads (default: OMP_NUM_THREADS, else SLURM_CPUS_PER_TASK, else every hardware thread)")
      ->type_name("T")
      ->check(kCount)
      ->group(group);
  app.add_flag("--exact", r.exact, "the direct evaluation of spec section 4 for every query (no fast path)")
      ->group(group);
  app.add_option("--block-size", r.block_size,
                 "queries per scheduler task (default 256; results do not depend on it)")
      ->type_name("N")
      ->check(kPositive)
      ->group(group);
  app.add_option("--chunk-size", r.chunk_size, "points per I/O chunk (default 65536)")
      ->type_name("N")
      ->check(kPositive)
      ->group(group);
  app.add_option(
         "--memory", r.memory,
         "memory budget (e.g. 4G; K, M, G, T are powers of 1024; default 90 % of physical memory): thin "
         "and project run out of core past it, with the same output; other jobs over it are refused before "
         "the index is built")
      ->type_name("SIZE")
      ->group(group);
  app.add_option("--report", r.report,
                 "parameters, counts, seconds per stage, queries per second, stop reasons")
      ->type_name("FILE.json")
      ->group(group);
  app.add_flag("--quiet", r.quiet, "no progress line and no summary")->group(group);
}

void add_scan_option(CLI::App& app, RunArgs& r) {
  app.add_option(
         "--scan", r.scan,
         "an E57 cloud's one scan to read, numbered from 0 as 'lsproj info' lists them (default: every "
         "scan, each posed, merged)")
      ->type_name("N")
      ->check(kCount)
      ->group("Input");
}

void add_out_of_core_options(CLI::App& app, RunArgs& r, PartArgs& part, const std::string& planned) {
  app.add_option("--temp", r.temp,
                 "where an out-of-core job keeps its temporary files (default: the output's directory); "
                 "they are unlinked as soon as created, so nothing is left behind")
      ->type_name("DIR")
      ->group("Run");
  app.add_option("--plan", part.plan, "run one part of a job planned by " + planned)
      ->type_name("DIR")
      ->group("Cluster");
  app.add_option("--part", part.part, "the part to run (default: SLURM_ARRAY_TASK_ID)")
      ->type_name("I")
      ->check(kCount)
      ->group("Cluster");
}

namespace {

// The progress of the job's stages on one line of stderr ("indexing 3 / 16 (19%), 4.1 s, 18 s
// left"), each stage timed from its first report.
std::function<void(const std::string&, std::size_t, std::size_t)> progress_printer() {
  struct Line {
    std::string stage;
    std::chrono::steady_clock::time_point start;
  };
  auto line = std::make_shared<Line>();
  return [line](const std::string& stage, std::size_t done, std::size_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (stage != line->stage) *line = {stage, now};
    const double s = std::chrono::duration<double>(now - line->start).count();
    if (total == 0) {  // a stage whose total is not known yet (reading a text file)
      std::fprintf(stderr, "\r%s %zu points, %.1f s", stage.c_str(), done, s);
      return;
    }
    const double eta = done > 0 ? s * static_cast<double>(total - done) / static_cast<double>(done) : 0.0;
    std::fprintf(stderr, "\r%s %zu / %zu (%.0f%%), %.1f s, %.0f s left   ", stage.c_str(), done, total,
                 100.0 * static_cast<double>(done) / static_cast<double>(total), s, eta);
    if (done == total) std::fputc('\n', stderr);
  };
}

}  // namespace

JobOptions RunArgs::job() const {
  JobOptions job;
  job.threads = threads;
  job.block_size = block_size;
  job.chunk_points = chunk_size;
  if (memory) {
    job.memory_budget = parse_memory_size(*memory);
    if (job.memory_budget == 0)
      throw UsageError("--memory expects a size such as 4G or 512M, got '" + *memory + "'");
  }
  job.temp_dir = temp.value_or("");
  job.report = report.value_or("");
  job.exact = exact;
  job.scan = scan;
  if (!quiet && ::isatty(2)) job.progress = progress_printer();
  return job;
}

Common common_from(const ProjectionArgs& p, const RunArgs& r) {
  return {p.params(), r.job(), r.quiet};
}

nlohmann::ordered_json report_of(const JobReport& r) {
  return nlohmann::ordered_json::parse(r.json);
}

void print_summary(const Common& c, const nlohmann::ordered_json& r) {
  if (c.quiet) return;
  const auto& p = r["projection"];
  std::fprintf(
      stderr,
      "%s: %zu queries, h = %.6g, %.0f queries/s on %d threads, %s path, %zu fallbacks (converged %zu, "
      "max-iters %zu, min-support %zu)\n",
      r["command"].get<std::string>().c_str(), p["queries"].get<std::size_t>(),
      r["params"]["h"].get<double>(), p["queries_per_second"].get<double>(), r["threads"].get<int>(),
      p["evaluation"].get<std::string>().c_str(), p["fast_path"]["fallbacks"].get<std::size_t>(),
      p["stop_reasons"]["converged"].get<std::size_t>(), p["stop_reasons"]["max_iters"].get<std::size_t>(),
      p["stop_reasons"]["min_support"].get<std::size_t>());
}

std::optional<std::vector<double>> numbers_of(const std::optional<std::string>& text,
                                              const std::string& option, std::size_t n, const char* form) {
  if (!text) return std::nullopt;
  std::stringstream ss(*text);
  std::string part;
  std::vector<double> v;
  while (std::getline(ss, part, ',')) {
    const auto x = parse_number(part);
    if (!x || !std::isfinite(*x)) throw UsageError(option + " expects " + form);
    v.push_back(*x);
  }
  if (v.size() != n) throw UsageError(option + " expects " + form);
  return v;
}

std::optional<Vec3> direction_from(const std::optional<std::string>& text) {
  const auto v = numbers_of(text, "--direction", 3, "X,Y,Z");
  if (!v) return std::nullopt;
  const Vec3 n((*v)[0], (*v)[1], (*v)[2]);
  if (!(n.norm() > 0)) throw UsageError("--direction must be non-zero");
  return n;
}

}  // namespace lsproj::cli
