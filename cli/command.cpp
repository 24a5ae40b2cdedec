#include "cli/command.hpp"

#include "cli/report.hpp"
#include "engine/auto_params.hpp"
#include "engine/memory.hpp"
#include "engine/scheduler.hpp"

#include <lsproj/errors.hpp>

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>

namespace lsproj::cli {

namespace {

// The command's threads for all of TBB: the scheduler's arenas, and the readers' parallel decoding
// (LAZ chunks), which run in no arena of their own. 0: every hardware thread.
void limit_parallelism(int threads) {
  static std::unique_ptr<tbb::global_control> limit;
  limit.reset();
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  static_cast<std::size_t>(threads));
}

// The key of an option: its first long name ("--scale"), or "-o" for the output.
std::string key_of(const std::string& names) {
  std::stringstream ss(names);
  std::string name, first;
  while (std::getline(ss, name, ',')) {
    if (first.empty()) first = name;
    if (name == "-o") return name;
    if (name.rfind("--", 0) == 0) return name;
  }
  return first;
}

Params params_from(const Args& a) {
  Params p;
  if (auto preset = value(a, "--preset")) {
    if (*preset != "paper") throw UsageError("unknown preset '" + *preset + "' (known: paper)");
    p = Params::paper();
  }
  if (auto s = value(a, "--scale")) {
    if (*s == "auto")
      p.scale.reset();
    else
      p.scale = number(a, "--scale", 1.0);
  }
  if (a.has("--eps")) p.eps = number(a, "--eps", 0.0);
  if (a.has("--max-iters")) {
    const double k = number(a, "--max-iters", 100);
    if (k < 1 || k != std::floor(k) || k > 1e9) throw UsageError("--max-iters expects an integer >= 1");
    p.max_iters = static_cast<int>(k);
  }
  if (a.has("--min-support")) p.min_support = count(a, "--min-support", 0);
  if (a.has("--scale-factor")) p.scale_factor = number(a, "--scale-factor", 1.0);
  if (a.has("--fit-scales"))
    p.fit_scales = static_cast<int>(std::min<std::size_t>(count(a, "--fit-scales", 1), 1000));
  if (auto w = value(a, "--normal-weights")) {
    if (*w != "on" && *w != "off") throw UsageError("--normal-weights expects on or off, not '" + *w + "'");
    p.normal_weights = *w == "on";
  }
  if (auto fit = value(a, "--fit")) {
    const auto f = parse_fit(*fit);
    if (!f) throw UsageError("unknown fit '" + *fit + "' (known: quadric, mean)");
    p.fit = *f;
  }
  if (auto err = validate(p); !err.empty()) throw UsageError(err);
  return p;
}

// A positive integer from the environment variable, or 0.
int positive_env(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return 0;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  return (*end == '\0' && n > 0 && n <= 1 << 16) ? static_cast<int>(n) : 0;
}

}  // namespace

CLI::Option* value_option(Command& c, const std::string& names, const std::string& type,
                          const std::string& help) {
  const std::string key = key_of(names);
  return c.app
      ->add_option_function<std::string>(
          names, [args = c.args, key](const std::string& v) { args->values[key] = v; }, help)
      ->type_name(type);
}

CLI::Option* flag_option(Command& c, const std::string& names, const std::string& help) {
  const std::string key = key_of(names);
  return c.app->add_flag_callback(
      names, [args = c.args, key] { args->flags[key] = true; }, help);
}

CLI::Option* positional(Command& c, const std::string& name, const std::string& help) {
  return c.app
      ->add_option_function<std::string>(
          name, [args = c.args](const std::string& v) { args->positional.push_back(v); }, help)
      ->required();
}

void add_projection_options(Command& c) {
  const auto option = [&](const std::string& names, const std::string& type, const std::string& help) {
    value_option(c, names, type, help)->group("Projection");
    c.args->projection_keys.push_back(key_of(names));
  };
  option("--fit", "quadric|mean",
         "surface fitted to the final working set: a weighted height quadric, the point projected onto it "
         "(default), or the paper's weighted mean p*");
  option(
      "--fit-scales", "N",
      "scales the quadric chooses from per point: h, h/sqrt(2), h/2, ..., the largest whose fit's residuals "
      "the cloud's noise explains (default 3; 1: the fit of the final working set's own weights)");
  option("--normal-weights", "on|off",
         "weigh the working set's points by their normals where the noise is low (default on: up to 1.25 "
         "spacings of estimated noise, with the automatic min-support)");
  option("--scale", "H|auto",
         "weight scale h in cloud units (default auto: the working set is the min-support nearest points, "
         "the quadric weighs them with 0.7 x the distance to the m-th nearest for the noise's support m)");
  option("--scale-factor", "F", "h = F x the median point spacing instead");
  option("--eps", "E", "convergence tolerance on t in cloud units (default 0: stop by min-support)");
  option("--max-iters", "K", "pass limit (default 100)");
  option("--min-support", "M",
         "stop before the working set drops below M points (0: never; default auto: 1.5 x 1.55 x the "
         "support for the cloud's estimated noise, 32 for a clean scan up to 512, up to 1.5 x more about "
         "0.25 spacings of noise, the fit falling back to its 0.8 x 1.55 x nearest where the whole set "
         "does not fit; at 512 1.1 x, growing with the fit's widening to 912 at 4 spacings of noise)");
  option("--preset", "paper", "h = 1, eps = 1e-4, 100 passes, no min-support, the mean (the paper exactly)");
}

void add_run_options(Command& c) {
  const std::string group = "Run";
  value_option(
      c, "--threads", "T",
      "worker threads (default: OMP_NUM_THREADS, else SLURM_CPUS_PER_TASK, else every hardware thread)")
      ->group(group);
  flag_option(c, "--exact", "the direct evaluation of spec section 4 for every query (no fast path)")
      ->group(group);
  value_option(c, "--block-size", "N",
               "queries per scheduler task (default 256; results do not depend on it)")
      ->group(group);
  value_option(c, "--chunk-size", "N", "points per I/O chunk (default 65536)")->group(group);
  value_option(
      c, "--memory", "SIZE",
      "memory budget (e.g. 4G; K, M, G, T are powers of 1024; default 90 % of physical memory): thin "
      "and project run out of core past it, with the same output; other jobs over it are refused before "
      "the index is built")
      ->group(group);
  value_option(c, "--report", "FILE.json",
               "parameters, counts, seconds per stage, queries per second, stop reasons")
      ->group(group);
  flag_option(c, "--quiet", "no progress line and no summary")->group(group);
}

void add_out_of_core_options(Command& c, const std::string& planned) {
  value_option(c, "--temp", "DIR",
               "where an out-of-core job keeps its temporary files (default: the output's directory); "
               "they are unlinked as soon as created, so nothing is left behind")
      ->group("Run");
  value_option(c, "--plan", "DIR", "run one part of a job planned by " + planned)->group("Cluster");
  value_option(c, "--part", "I", "the part to run (default: SLURM_ARRAY_TASK_ID)")->group("Cluster");
}

double number(const Args& a, const std::string& key, double fallback) {
  const auto it = a.values.find(key);
  if (it == a.values.end()) return fallback;
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size() || !std::isfinite(v)) throw std::invalid_argument("");
    return v;
  } catch (const std::exception&) {
    throw UsageError(key + " expects a number, got '" + it->second + "'");
  }
}

std::size_t count(const Args& a, const std::string& key, std::size_t fallback) {
  const double v = number(a, key, static_cast<double>(fallback));
  if (v < 0 || v != std::floor(v) || v > 1e15) throw UsageError(key + " expects a non-negative integer");
  return static_cast<std::size_t>(v);
}

std::optional<std::string> value(const Args& a, const std::string& key) {
  const auto it = a.values.find(key);
  return it == a.values.end() ? std::nullopt : std::optional(it->second);
}

std::string required(const Args& a, const std::string& key) {
  auto v = value(a, key);
  if (!v || v->empty()) throw UsageError("missing " + key);
  return *v;
}

std::optional<std::vector<double>> numbers_of(const Args& a, const std::string& key, std::size_t n,
                                              const char* form) {
  auto d = value(a, key);
  if (!d) return std::nullopt;
  std::stringstream ss(*d);
  std::string part;
  std::vector<double> v;
  while (std::getline(ss, part, ',')) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (used != part.size() || !std::isfinite(v.back())) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw UsageError(key + " expects " + form);
    }
  }
  if (v.size() != n) throw UsageError(key + " expects " + form);
  return v;
}

Common common_from(const Args& a) {
  Common c;
  c.params = params_from(a);
  if (a.has("--threads")) {
    c.run.threads = static_cast<int>(count(a, "--threads", 0));
    c.threads_from = "--threads";
  } else if (const int omp = positive_env("OMP_NUM_THREADS")) {
    c.run.threads = omp;
    c.threads_from = "OMP_NUM_THREADS";
  } else if (const int slurm = positive_env("SLURM_CPUS_PER_TASK")) {
    c.run.threads = slurm;
    c.threads_from = "SLURM_CPUS_PER_TASK";
  } else {
    c.threads_from = "hardware";
  }
  limit_parallelism(c.run.threads);
  c.run.block_size = std::max<std::size_t>(1, count(a, "--block-size", 256));
  c.chunk = std::max<std::size_t>(1, count(a, "--chunk-size", c.chunk));
  if (auto m = value(a, "--memory")) {
    c.memory_budget = parse_size(m->c_str());
    if (c.memory_budget == 0)
      throw UsageError("--memory expects a size such as 4G or 512M, got '" + *m + "'");
  } else {
    c.memory_budget =
        static_cast<std::size_t>(kDefaultMemoryShare * static_cast<double>(physical_memory_bytes()));
  }
  if (auto t = value(a, "--temp")) c.temp_dir = *t;
  c.report = value(a, "--report");
  c.quiet = a.flag("--quiet");
  c.exact = a.flag("--exact");
  c.run.exact = c.exact;
  c.run.progress = progress_line(c, "projecting");
  return c;
}

std::function<void(std::size_t, std::size_t)> progress_line(const Common& c, const char* stage) {
  if (c.quiet || !::isatty(2)) return {};
  return [stage, start = std::chrono::steady_clock::now()](std::size_t done, std::size_t total) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (total == 0) {  // a stage whose total is not known yet (reading a text file)
      std::fprintf(stderr, "\r%s %zu points, %.1f s", stage, done, s);
      return;
    }
    const double eta = done > 0 ? s * static_cast<double>(total - done) / static_cast<double>(done) : 0.0;
    std::fprintf(stderr, "\r%s %zu / %zu (%.0f%%), %.1f s, %.0f s left   ", stage, done, total,
                 100.0 * static_cast<double>(done) / static_cast<double>(total), s, eta);
    if (done == total) std::fputc('\n', stderr);
  };
}

std::string gigabytes(std::size_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f GiB", static_cast<double>(bytes) / (1u << 30));
  return buf;
}

std::size_t attribute_bytes_of(const Cloud& cloud) {
  std::size_t bytes = 0;
  for (const auto& a : cloud.attributes) bytes += size_of(a.type());
  return bytes;
}

Prepared prepare(const Cloud& cloud, const Common& c, StageTimer& timer, std::size_t queries) {
  Prepared p;
  p.estimated_bytes = estimated_job_bytes(cloud.size(), attribute_bytes_of(cloud), queries);
  if (c.memory_budget > 0 && p.estimated_bytes > c.memory_budget)
    throw UsageError(
        "the job needs about " + gigabytes(p.estimated_bytes) + " in memory for " +
        std::to_string(cloud.size()) + " points, above the memory budget of " + gigabytes(c.memory_budget) +
        " (--memory; default 90 % of physical memory); only the fast path of thin and project runs out " +
        "of core: the smallest budget that works here is --memory " +
        std::to_string(p.estimated_bytes / (1 << 20) + 1) + "M");
  // --exact needs the index too: the defaults' estimates read it, and the direct evaluation runs on
  // its points (in its order, which the fast path's sets keep).
  timer.time("index", [&] { p.index.emplace(build_index(cloud.view(), c.run)); });
  timer.time("spacing", [&] { p.params = resolve(c.params, cloud.view(), *p.index, c.run); });
  return p;
}

ReadInput read_within_budget(const std::string& input, const Common& c, const std::string& temp_dir,
                             const std::function<bool(std::size_t, std::size_t)>& fits) {
  auto source = io::open_source(input);
  ReadInput r;
  r.loaded.cloud = source->schema();
  const std::size_t attribute_bytes = attribute_bytes_of(r.loaded.cloud);
  Cloud chunk = source->schema();
  const auto progress = progress_line(c, "reading");
  while (source->read(chunk, c.chunk) > 0) {
    if (r.spill) {
      r.spill->add(chunk.view());
      if (progress) progress(r.spill->size(), 0);
      continue;
    }
    r.loaded.cloud.append(chunk);
    if (progress) progress(r.loaded.cloud.size(), 0);
    if (may_go_out_of_core(c) && !fits(r.loaded.cloud.size(), attribute_bytes)) r.spill_loaded(temp_dir);
  }
  r.loaded.layout = source->layout();
  if (r.spill) r.spill->finish();
  if (progress && r.size() > 0) progress(r.size(), r.size());
  if (r.size() == 0) throw InputError(input, "", "the cloud has no points");
  return r;
}

void ReadInput::spill_loaded(const std::string& temp_dir) {
  spill = std::make_unique<PointSpill>(temp_dir);
  spill->add(loaded.cloud.view());
  loaded.cloud = loaded.cloud.empty_like();
}

SpilledIndex index_spill(PointSpill& spill, std::size_t subtree_points, const Common& c, StageTimer& timer) {
  tbb::task_arena arena(thread_count(c.run));
  OutOfCoreBuildStats build;
  SpatialIndex index = timer.time("index", [&] {
    OutOfCoreBuild how;
    how.subtree_points = subtree_points;
    how.progress = progress_line(c, "indexing (subtrees)");
    return arena.execute([&] { return build_out_of_core_index(spill, how, &build); });
  });
  const ResolvedParams params = timer.time("spacing", [&] {
    const ResolvedParams p = resolve(c.params, spill.columns(), index, c.run, [&] { spill.release_pages(); });
    spill.release_pages();
    index.release_pages();
    return p;
  });
  return {std::move(index), params, build};
}

std::optional<Vec3> direction_from(const Args& a) {
  const auto v = numbers_of(a, "--direction", 3, "X,Y,Z");
  if (!v) return std::nullopt;
  const Vec3 n((*v)[0], (*v)[1], (*v)[2]);
  if (!(n.norm() > 0)) throw UsageError("--direction must be non-zero");
  return n;
}

FileSummary summarize_file(const std::string& path, std::size_t chunk_points) {
  auto source = io::open_source(path);
  FileSummary s;
  s.schema = source->schema();
  Cloud chunk = source->schema();
  while (source->read(chunk, chunk_points) > 0) {
    const Bounds b = chunk.bounds();
    s.bounds.min = s.points == 0 ? b.min : s.bounds.min.cwiseMin(b.min);
    s.bounds.max = s.points == 0 ? b.max : s.bounds.max.cwiseMax(b.max);
    s.bounds.empty = false;
    s.points += chunk.size();
  }
  s.layout = source->layout();
  return s;
}

io::LoadedCloud load_nonempty(const std::string& path, std::size_t chunk) {
  auto loaded = io::read_cloud(path, chunk);
  if (loaded.cloud.empty()) throw InputError(path, "", "the cloud has no points");
  return loaded;
}

std::string with_extension(const std::string& path, const std::string& ext) {
  return std::filesystem::path(path).replace_extension(ext).string();
}

}  // namespace lsproj::cli
