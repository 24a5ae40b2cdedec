#include "cli/command.hpp"

#include <lsproj/errors.hpp>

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

Common common_from(const Args& a) {
  Common c;
  c.params = params_from(a);
  if (a.has("--threads")) c.job.threads = static_cast<int>(count(a, "--threads", 0));
  c.job.block_size = std::max<std::size_t>(1, count(a, "--block-size", 256));
  c.job.chunk_points = std::max<std::size_t>(1, count(a, "--chunk-size", c.job.chunk_points));
  if (auto m = value(a, "--memory")) {
    c.job.memory_budget = parse_memory_size(*m);
    if (c.job.memory_budget == 0)
      throw UsageError("--memory expects a size such as 4G or 512M, got '" + *m + "'");
  }
  if (auto t = value(a, "--temp")) c.job.temp_dir = *t;
  c.job.report = value(a, "--report").value_or("");
  c.quiet = a.flag("--quiet");
  c.job.exact = a.flag("--exact");
  if (!c.quiet && ::isatty(2)) c.job.progress = progress_printer();
  return c;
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

std::optional<Vec3> direction_from(const Args& a) {
  const auto v = numbers_of(a, "--direction", 3, "X,Y,Z");
  if (!v) return std::nullopt;
  const Vec3 n((*v)[0], (*v)[1], (*v)[2]);
  if (!(n.norm() > 0)) throw UsageError("--direction must be non-zero");
  return n;
}

std::string with_extension(const std::string& path, const std::string& ext) {
  return std::filesystem::path(path).replace_extension(ext).string();
}

}  // namespace lsproj::cli
