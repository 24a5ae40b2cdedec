#include "cli/commands.hpp"

#include "engine/auto_params.hpp"
#include "ops/contour.hpp"
#include "ops/curve.hpp"
#include "ops/normals.hpp"
#include "engine/params.hpp"
#include "ops/register.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin.hpp"
#include "io/atomic_file.hpp"
#include <lsproj/errors.hpp>
#include "io/bspline.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/ply.hpp"
#include "io/text.hpp"
#include "io/transform.hpp"
#include "kernels/weights.hpp"

#include <nlohmann/json.hpp>
#include <tbb/info.h>

#include <chrono>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <unistd.h>

namespace lsproj::cli {

namespace {

using json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

constexpr const char* kUsageText = R"(usage:
  lsproj info FILE
  lsproj project --cloud CLOUD --queries QUERIES -o OUT.ply [--direction X,Y,Z] [options]
  lsproj thin INPUT -o OUTPUT [options]
  lsproj normals INPUT -o OUTPUT [--orient none|mst] [--method pca|projection] [--neighbours K] [options]
  lsproj register --source A --target B -o TRANSFORM.txt [--pairing lsp|closest] [--init T.txt] [--icp-iters N] [options]
  lsproj curve --cloud CLOUD --curve CURVE.xyz|CURVE.json -o OUT.json [--samples N] [--smooth L] [--xyz OUT.xyz] [options]
  lsproj contour --image IMAGE.pgm|png --threshold T -o OUT.json [--circle CX,CY,R] [--boundary] [--png OUT.png] [options]
  lsproj demo [--surface sphere|wave] [--points N] [--noise SIGMA] [--out DIR] [options]
options:
  --fit quadric|mean  surface fitted to the final working set: a weighted height quadric, the point
                      projected onto it (default), or the paper's weighted mean p*
  --scale H|auto      weight scale h in cloud units (default auto: 0.7 x the distance to the M-th
                      nearest point, M the min-support)
  --scale-factor F    h = F x the median point spacing instead
  --eps E             convergence tolerance on t in cloud units (default 0: stop by min-support)
  --max-iters K       pass limit (default 100)
  --min-support M     stop before the working set drops below M points (0: never; default auto:
                      from the cloud's estimated noise, 32 for a clean scan up to 512)
  --preset paper      h = 1, eps = 1e-4, 100 passes, no min-support, the mean (the paper exactly)
  --threads T         worker threads (default: all)
  --exact             the direct evaluation of spec section 4 for every query (no fast path)
  --chunk-size N      points per I/O chunk (default 65536)
  --report FILE.json  parameters, counts, seconds per stage, queries per second, stop reasons
  --quiet             no progress line and no summary
normals options:
  --method fit        the normal of the surface fitted to each point's final LSP working set, at p*
                      (default; PCA where the fit kept the mean); pca: PCA of that working set;
                      projection: the paper's direction p* - p, PCA only where p* = p
  --orient mst|none   propagate a consistent sign over the k-neighbour graph's MST (default mst)
  --neighbours K      k of that graph, and the fewest points a PCA uses (default 10)
curve and contour options:
  --samples N         points along the curve (curve: 200, contour: 128)
  --smooth L          lambda of the second-difference fairing of the projected points (default 1)
  --tolerance D       contour: stop when no sample moves farther than D pixels (default 0.01)
  --rounds K          contour: round limit (default 200)
register options:
  --pairing lsp       pairs: LSP projections onto the target (default) or closest target points
  --init T.txt        start from this 4 x 4 transform; --icp-iters N: iteration limit (default 60)
formats by extension: .ply .xyz .txt .pts .csv .las
exit codes: 0 ok, 2 usage, 3 bad input, 4 cannot write
)";

// ---- argument parsing ----

struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
};

const std::vector<std::string> kValueOptions = {"--cloud", "--queries", "-o", "--output", "--direction", "--scale", "--eps",
                                                "--max-iters", "--min-support", "--preset", "--fit", "--scale-factor", "--threads", "--report",
                                                "--chunk-size", "--block-size", "--points", "--noise", "--out", "--seed", "--surface",
                                                "--orient", "--method", "--neighbours",
                                                "--source", "--target", "--pairing", "--init", "--icp-iters",
                                                "--curve", "--samples", "--smooth", "--xyz", "--image", "--threshold",
                                                "--circle", "--tolerance", "--rounds", "--png"};
const std::vector<std::string> kFlagOptions = {"--exact", "--quiet", "--boundary"};

Args parse(const std::vector<std::string>& argv, std::size_t first) {
  Args a;
  for (std::size_t i = first; i < argv.size(); ++i) {
    std::string key = argv[i], value;
    const bool has_eq = key.rfind("--", 0) == 0 && key.find('=') != std::string::npos;
    if (has_eq) {
      value = key.substr(key.find('=') + 1);
      key = key.substr(0, key.find('='));
    }
    if (std::find(kFlagOptions.begin(), kFlagOptions.end(), key) != kFlagOptions.end()) {
      a.flags[key] = true;
    } else if (std::find(kValueOptions.begin(), kValueOptions.end(), key) != kValueOptions.end()) {
      if (!has_eq) {
        if (i + 1 >= argv.size()) throw UsageError("option " + key + " needs a value");
        value = argv[++i];
      }
      if (key == "--output") key = "-o";
      a.values[key] = value;
    } else if (key.size() > 1 && key[0] == '-' && !std::isdigit(static_cast<unsigned char>(key[1]))) {
      throw UsageError("unknown option '" + key + "'");
    } else {
      a.positional.push_back(key);
    }
  }
  return a;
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

Params params_from(const Args& a) {
  Params p;
  if (auto preset = value(a, "--preset")) {
    if (*preset != "paper") throw UsageError("unknown preset '" + *preset + "' (known: paper)");
    p = Params::paper();
  }
  if (auto s = value(a, "--scale")) {
    if (*s == "auto") p.scale.reset();
    else p.scale = number(a, "--scale", 1.0);
  }
  if (a.values.count("--eps")) p.eps = number(a, "--eps", 0.0);
  if (a.values.count("--max-iters")) {
    const double k = number(a, "--max-iters", 100);
    if (k < 1 || k != std::floor(k) || k > 1e9) throw UsageError("--max-iters expects an integer >= 1");
    p.max_iters = static_cast<int>(k);
  }
  if (a.values.count("--min-support")) p.min_support = count(a, "--min-support", 0);
  if (a.values.count("--scale-factor")) p.scale_factor = number(a, "--scale-factor", 1.0);
  if (auto fit = value(a, "--fit")) {
    const auto f = parse_fit(*fit);
    if (!f) throw UsageError("unknown fit '" + *fit + "' (known: quadric, mean)");
    p.fit = *f;
  }
  if (auto err = validate(p); !err.empty()) throw UsageError(err);
  return p;
}

struct Common {
  Params params;
  RunOptions run;
  std::size_t chunk = 1 << 16;
  std::optional<std::string> report;
  bool quiet = false;
  bool exact = false;
};

Common common_from(const Args& a) {
  Common c;
  c.params = params_from(a);
  c.run.threads = static_cast<int>(count(a, "--threads", 0));
  c.run.block_size = std::max<std::size_t>(1, count(a, "--block-size", 256));
  c.chunk = std::max<std::size_t>(1, count(a, "--chunk-size", c.chunk));
  c.report = value(a, "--report");
  c.quiet = a.flags.count("--quiet") > 0;
  c.exact = a.flags.count("--exact") > 0;
  c.run.exact = c.exact;
  if (!c.quiet && ::isatty(2)) {
    c.run.progress = [start = Clock::now()](std::size_t done, std::size_t total) {
      const double s = std::chrono::duration<double>(Clock::now() - start).count();
      std::fprintf(stderr, "\rprojecting %zu / %zu (%.0f%%), %.1f s", done, total, 100.0 * done / total, s);
      if (done == total) std::fputc('\n', stderr);
    };
  }
  return c;
}

// ---- reporting ----

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

json params_json(const ResolvedParams& r) {
  return {{"h", r.h}, {"auto_scale", r.auto_scale}, {"spacing", r.spacing}, {"eps", r.eps},
          {"max_iters", r.max_iters}, {"min_support", r.min_support}, {"fit", name_of(r.fit)}, {"noise", r.noise}};
}

json stats_json(const std::vector<Projection>& results, double project_seconds, bool exact, const FastCounters& fast) {
  const auto s = summarize(results);
  const double n = static_cast<double>(results.size());
  return {{"queries", results.size()},
          {"queries_per_second", project_seconds > 0 ? n / project_seconds : 0.0},
          {"evaluation", exact ? "direct" : "fast"},
          {"fitted_surfaces", {{"quadric", s.surfaces[2]}, {"plane", s.surfaces[1]}, {"mean", s.surfaces[0]}}},
          {"kernels", kernels::kernel_isa()},
          {"fast_path", {{"certified_decisions", fast.certified_decisions}, {"exact_pass_one", fast.tightened},
                         {"exact_pass_one_reasons", {{"opened_completely", fast.tightened - fast.pass_one_returned},
                                                     {"returned", fast.pass_one_returned}}},
                         {"min_support_heaviest", fast.heaviest},
                         {"fallbacks", fast.fallbacks},
                         {"direct_by_cost", fast.direct_by_cost},
                         {"mean_leaves_weighed", n > 0 ? fast.leaves_weighed / n : 0.0},
                         {"mean_nodes_bounded", n > 0 ? fast.nodes_bounded / n : 0.0},
                         {"mean_refinement_rounds", n > 0 ? fast.refinement_rounds / n : 0.0}}},
          {"stop_reasons", {{"converged", s.stops[0]}, {"max_iters", s.stops[1]}, {"min_support", s.stops[2]}}},
          {"mean_iterations", n > 0 ? s.iterations_total / n : 0.0},
          {"mean_support", n > 0 ? s.support_total / n : 0.0}};
}

int threads_of(const RunOptions& r) { return r.threads > 0 ? r.threads : tbb::info::default_concurrency(); }

// The report file is opened before the work, so an unwritable path fails fast; written at the end.
struct ReportFile {
  explicit ReportFile(const std::optional<std::string>& path) {
    if (path) file.emplace(*path);
  }
  void write(const json& j) {
    if (!file) return;
    file->write(j.dump(2) + "\n");
    file->commit();
  }
  std::optional<io::AtomicFile> file;
};

// The stages between reading and projecting, shared by thin and project: the fast path's index
// (none with --exact) and the parameters resolved against the cloud, whose spacing search reuses
// that index when there is one.
struct Prepared {
  std::optional<SpatialIndex> index;
  ResolvedParams params;
  double index_s = 0.0, spacing_s = 0.0;
  const SpatialIndex* index_or_null() const { return index ? &*index : nullptr; }
};

Prepared prepare(const Cloud& cloud, const Common& c) {
  Prepared p;
  auto t0 = Clock::now();
  if (!c.exact) p.index.emplace(build_index(cloud.view(), c.run));
  p.index_s = seconds_since(t0);
  t0 = Clock::now();
  if (p.index) {
    p.params = resolve(c.params, cloud.view(), *p.index, c.run);
  } else {  // --exact: the defaults' estimates still read an index, built for them alone
    const SpatialIndex estimates = build_index(cloud.view(), c.run);
    p.params = resolve(c.params, cloud.view(), estimates, c.run);
  }
  p.spacing_s = seconds_since(t0);
  return p;
}

json seconds_json(double read_s, const Prepared& p, double project_s, double write_s) {
  return {{"read", read_s}, {"spacing", p.spacing_s}, {"index", p.index_s}, {"project", project_s}, {"write", write_s},
          {"total", read_s + p.spacing_s + p.index_s + project_s + write_s}};
}

io::LoadedCloud load_nonempty(const std::string& path, std::size_t chunk) {
  auto loaded = io::read_cloud(path, chunk);
  if (loaded.cloud.empty()) throw InputError(path, "", "the cloud has no points");
  return loaded;
}

// ---- commands ----

int cmd_info(const Args& a) {
  if (a.positional.size() != 1) throw UsageError("info takes one FILE");
  const std::string path = a.positional[0];
  const auto loaded = io::read_cloud(path, std::max<std::size_t>(1, count(a, "--chunk-size", 1 << 16)));
  const Cloud& c = loaded.cloud;
  const auto b = c.bounds();
  std::cout << "file: " << path << "\n";
  std::cout << "format: " << io::describe(loaded.layout) << "\n";
  std::cout << "points: " << c.size() << "\n";
  if (!b.empty) {
    std::string line = "bounds: min";
    for (int a = 0; a < 3; ++a) io::append_double(line += ' ', b.min[a]);
    line += "  max";
    for (int a = 0; a < 3; ++a) io::append_double(line += ' ', b.max[a]);
    std::cout << line << "\n";
    std::cout << "diagonal: " << b.diagonal() << "\n";
  }
  std::cout << "attributes:";
  if (c.attributes.empty()) std::cout << " (none)";
  for (const auto& at : c.attributes) std::cout << " " << at.name() << ":" << name_of(at.type());
  std::cout << "\n";
  std::cout << "spacing: " << estimate_spacing(c.view())
            << " (median distance to the nearest distinct neighbour, sampled)\n";
  return kOk;
}

// Reads, thins and writes one file; fills `report` (shared by thin and demo).
std::vector<Projection> thin_file(const std::string& input, const std::string& output, const Common& c, json& report) {
  auto t0 = Clock::now();
  auto loaded = load_nonempty(input, c.chunk);
  const double read_s = seconds_since(t0);
  Cloud& cloud = loaded.cloud;
  const auto bounds = cloud.bounds();

  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, bounds);
  Prepared prep = prepare(cloud, c);
  t0 = Clock::now();
  FastCounters fast;
  auto results = thin_in_place(cloud, prep.params, c.run, prep.index_or_null(), &fast);
  prep.index.reset();  // its memory is not needed for writing
  const double project_s = seconds_since(t0);

  t0 = Clock::now();
  io::write_chunks(*sink, cloud, c.chunk);
  const double write_s = seconds_since(t0);

  report["command"] = "thin";
  report["input"] = input;
  report["output"] = output;
  report["threads"] = threads_of(c.run);
  report["params"] = params_json(prep.params);
  report["points"] = cloud.size();
  report["seconds"] = seconds_json(read_s, prep, project_s, write_s);
  report["projection"] = stats_json(results, project_s, c.exact, fast);
  return results;
}

void print_summary(const Common& c, const json& r) {
  if (c.quiet) return;
  const auto& p = r["projection"];
  std::fprintf(stderr, "%s: %zu queries, h = %.6g, %.0f queries/s on %d threads, %s path, %zu fallbacks (converged %zu, max-iters %zu, min-support %zu)\n",
               r["command"].get<std::string>().c_str(), p["queries"].get<std::size_t>(), r["params"]["h"].get<double>(),
               p["queries_per_second"].get<double>(), r["threads"].get<int>(), p["evaluation"].get<std::string>().c_str(),
               p["fast_path"]["fallbacks"].get<std::size_t>(),
               p["stop_reasons"]["converged"].get<std::size_t>(), p["stop_reasons"]["max_iters"].get<std::size_t>(),
               p["stop_reasons"]["min_support"].get<std::size_t>());
}

int cmd_thin(const Args& a) {
  if (a.positional.size() != 1) throw UsageError("thin takes one INPUT");
  const Common c = common_from(a);
  ReportFile report_file(c.report);
  json report;
  thin_file(a.positional[0], required(a, "-o"), c, report);
  report_file.write(report);
  print_summary(c, report);
  return kOk;
}

// Oriented normals (spec §5.2): every input attribute kept, nx ny nz added (float32, PLY's custom)
// or overwritten where the input has them.
NormalOptions normal_options_from(const Args& a) {
  NormalOptions o;
  const std::string orient = value(a, "--orient").value_or("mst"), method = value(a, "--method").value_or("fit");
  if (orient == "none") o.orient = Orientation::none;
  else if (orient != "mst") throw UsageError("unknown --orient '" + orient + "' (known: none, mst)");
  if (method == "projection") o.method = NormalMethod::projection;
  else if (method == "pca") o.method = NormalMethod::pca;
  else if (method != "fit") throw UsageError("unknown --method '" + method + "' (known: fit, pca, projection)");
  o.neighbours = count(a, "--neighbours", o.neighbours);
  if (o.neighbours < 2 || o.neighbours > 1000) throw UsageError("--neighbours expects an integer in [2, 1000]");
  return o;
}

int cmd_normals(const Args& a) {
  if (a.positional.size() != 1) throw UsageError("normals takes one INPUT");
  const Common c = common_from(a);
  const NormalOptions options = normal_options_from(a);
  const std::string input = a.positional[0], output = required(a, "-o");
  if (io::format_of(output) == io::Format::las) throw UsageError("LAS point records have no normal fields: write .ply, .xyz or .csv");
  ReportFile report_file(c.report);
  auto t0 = Clock::now();
  auto loaded = load_nonempty(input, c.chunk);
  const double read_s = seconds_since(t0);
  Cloud& cloud = loaded.cloud;
  std::size_t column[3];
  for (int k = 0; k < 3; ++k) {
    const std::string name = std::string("n") + "xyz"[k];
    column[k] = cloud.find(name) ? static_cast<std::size_t>(cloud.find(name) - cloud.attributes.data())
                                 : cloud.add_attribute(name, ScalarType::f32);
  }
  auto sink = io::open_sink(output, cloud, cloud.size(), loaded.layout, cloud.bounds());
  Prepared prep = prepare(cloud, c);
  t0 = Clock::now();
  FastCounters fast;
  NormalStats stats;
  const auto normals = estimate_normals(cloud.view(), prep.params, options, c.run, prep.index_or_null(), &stats, &fast);
  prep.index.reset();
  const double normals_s = seconds_since(t0);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    for (int k = 0; k < 3; ++k) cloud.attributes[column[k]].set(i, normals[i][k]);
  t0 = Clock::now();
  io::write_chunks(*sink, cloud, c.chunk);
  const double write_s = seconds_since(t0);

  json report;
  report["command"] = "normals";
  report["input"] = input;
  report["output"] = output;
  report["threads"] = threads_of(c.run);
  report["params"] = params_json(prep.params);
  report["method"] = options.method == NormalMethod::fit ? "fit" : options.method == NormalMethod::pca ? "pca" : "projection";
  report["orient"] = options.orient == Orientation::mst ? "mst" : "none";
  report["neighbours"] = options.neighbours;
  report["points"] = cloud.size();
  report["seconds"] = seconds_json(read_s, prep, normals_s, write_s);
  report["normals"] = {{"from_fit", stats.from_fit}, {"from_projection", stats.from_projection}, {"from_pca", stats.from_pca},
                       {"flipped", stats.flipped}, {"components", stats.components},
                       {"points_per_second", normals_s > 0 ? cloud.size() / normals_s : 0.0}};
  report_file.write(report);
  if (!c.quiet)
    std::fprintf(stderr, "normals: %zu points, h = %.6g, %zu from the fitted surface, %zu from the projection, %zu by PCA, %zu flipped, %zu components, %.0f points/s\n",
                 cloud.size(), prep.params.h, stats.from_fit, stats.from_projection, stats.from_pca, stats.flipped, stats.components,
                 report["normals"]["points_per_second"].get<double>());
  return kOk;
}

// ICP of source onto target with LSP (or closest-point) pairs; writes the 4 x 4 transform.
int cmd_register(const Args& a) {
  if (!a.positional.empty()) throw UsageError("register takes no positional arguments");
  const Common c = common_from(a);
  const std::string source_path = required(a, "--source"), target_path = required(a, "--target"), output = required(a, "-o");
  IcpOptions o;
  const std::string pairing = value(a, "--pairing").value_or("lsp");
  if (pairing == "closest") o.pairing = Correspondence::closest_point;
  else if (pairing != "lsp") throw UsageError("unknown --pairing '" + pairing + "' (known: lsp, closest)");
  const std::size_t iters = count(a, "--icp-iters", static_cast<std::size_t>(o.max_iters));
  if (iters < 1 || iters > 100000) throw UsageError("--icp-iters expects an integer in [1, 100000]");
  o.max_iters = static_cast<int>(iters);
  if (auto init = value(a, "--init")) o.initial = io::read_transform(*init);
  ReportFile report_file(c.report);
  io::AtomicFile out(output);  // fails before the work when the output cannot be written
  auto t0 = Clock::now();
  const auto source = load_nonempty(source_path, c.chunk);
  const auto target = load_nonempty(target_path, c.chunk);
  const double read_s = seconds_since(t0);
  Common for_target = c;
  for_target.exact = c.exact || o.pairing == Correspondence::closest_point;  // no LSP index needed then
  const Prepared prep = prepare(target.cloud, for_target);
  t0 = Clock::now();
  const IcpResult r = register_icp(source.cloud.view(), target.cloud.view(), prep.params, o, c.run, prep.index_or_null());
  const double icp_s = seconds_since(t0);
  out.write(io::format_transform(r.transform));
  out.commit();
  std::fputs(io::format_transform(r.transform).c_str(), stdout);
  std::printf("rms %.9g after %d iterations (%s)\n", r.rms, r.iterations, r.converged ? "converged" : "iteration limit");

  json report;
  report["command"] = "register";
  report["source"] = source_path;
  report["target"] = target_path;
  report["output"] = output;
  report["pairing"] = pairing;
  report["threads"] = threads_of(c.run);
  report["params"] = params_json(prep.params);
  report["points"] = {{"source", source.cloud.size()}, {"target", target.cloud.size()}};
  report["seconds"] = seconds_json(read_s, prep, icp_s, 0.0);
  json rows = json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({r.transform(i, 0), r.transform(i, 1), r.transform(i, 2), r.transform(i, 3)});
  report["transform"] = rows;
  report["rms"] = r.rms;
  report["iterations"] = r.iterations;
  report["converged"] = r.converged;
  report["rms_history"] = r.rms_history;
  report_file.write(report);
  return kOk;
}

// A comma-separated list of `n` finite numbers ("X,Y,Z"), or nullopt when the option is absent.
std::optional<std::vector<double>> numbers_of(const Args& a, const std::string& key, std::size_t n, const char* form) {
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

std::optional<Vec3> direction_from(const Args& a) {
  const auto v = numbers_of(a, "--direction", 3, "X,Y,Z");
  if (!v) return std::nullopt;
  const Vec3 n((*v)[0], (*v)[1], (*v)[2]);
  if (!(n.norm() > 0)) throw UsageError("--direction must be non-zero");
  return n;
}

Cloud projection_cloud(const std::vector<Projection>& results) {
  Cloud out;
  const std::size_t nx = out.add_attribute("nx", ScalarType::f64), ny = out.add_attribute("ny", ScalarType::f64),
                    nz = out.add_attribute("nz", ScalarType::f64), t = out.add_attribute("t", ScalarType::f64),
                    it = out.add_attribute("iterations", ScalarType::u32),
                    sup = out.add_attribute("support", ScalarType::u32), stop = out.add_attribute("stop", ScalarType::u8);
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

int cmd_project(const Args& a) {
  if (!a.positional.empty()) throw UsageError("project takes no positional arguments");
  const Common c = common_from(a);
  const auto direction = direction_from(a);
  const std::string cloud_path = required(a, "--cloud"), query_path = required(a, "--queries"), output = required(a, "-o");
  ReportFile report_file(c.report);
  auto t0 = Clock::now();
  const auto cloud = load_nonempty(cloud_path, c.chunk);
  const auto queries = io::read_cloud(query_path, c.chunk);
  const double read_s = seconds_since(t0);
  Cloud schema = projection_cloud({});
  auto sink = io::open_sink(output, schema, queries.cloud.size(), io::Layout{}, {});
  const Prepared prep = prepare(cloud.cloud, c);
  t0 = Clock::now();
  FastCounters fast;
  const auto results = project_queries(cloud.cloud.view(), queries.cloud.view(), prep.params, direction, c.run,
                                       prep.index_or_null(), &fast);
  const double project_s = seconds_since(t0);
  t0 = Clock::now();
  sink->write(projection_cloud(results));
  sink->commit();
  const double write_s = seconds_since(t0);

  json report;
  report["command"] = "project";
  report["cloud"] = cloud_path;
  report["queries"] = query_path;
  report["output"] = output;
  report["mode"] = direction ? "dp" : "lsp";
  if (direction) report["direction"] = {direction->x(), direction->y(), direction->z()};
  report["threads"] = threads_of(c.run);
  report["params"] = params_json(prep.params);
  report["points"] = cloud.cloud.size();
  report["seconds"] = seconds_json(read_s, prep, project_s, write_s);
  report["projection"] = stats_json(results, project_s, c.exact, fast);
  report_file.write(report);
  print_summary(c, report);
  return kOk;
}

// The path beside `path` with its extension replaced ("out.json" -> "out.xyz").
std::string with_extension(const std::string& path, const std::string& ext) {
  return std::filesystem::path(path).replace_extension(ext).string();
}

double smoothing_of(const Args& a) {
  const double l = number(a, "--smooth", 1.0);
  if (l < 0) throw UsageError("--smooth expects a number >= 0");
  return l;
}

std::size_t samples_of(const Args& a, std::size_t fallback) {
  const std::size_t n = count(a, "--samples", fallback);
  if (n < 4 || n > 10000000) throw UsageError("--samples expects an integer in [4, 10^7]");
  return n;
}

// A curve onto a cloud (spec §5.3): sample, LSP-project, smooth, interpolate by a B-spline.
int cmd_curve(const Args& a) {
  if (!a.positional.empty()) throw UsageError("curve takes no positional arguments");
  const Common c = common_from(a);
  const std::string cloud_path = required(a, "--cloud"), curve_path = required(a, "--curve"), output = required(a, "-o");
  const std::string xyz = value(a, "--xyz").value_or(with_extension(output, ".xyz"));
  const std::size_t samples = samples_of(a, 200);
  const double lambda = smoothing_of(a);
  ReportFile report_file(c.report);
  io::AtomicFile out(output);
  auto t0 = Clock::now();
  const auto cloud = load_nonempty(cloud_path, c.chunk);
  std::vector<Vec3> sampled;
  std::string curve_kind;
  if (std::filesystem::path(curve_path).extension() == ".json") {
    sampled = sample_curve(io::read_bspline(curve_path), samples);
    curve_kind = "bspline";
  } else {
    const auto poly = io::read_cloud(curve_path, c.chunk).cloud;
    if (poly.size() < 2) throw InputError(curve_path, "", "a polyline needs at least 2 points");
    bool moves = false;
    for (std::size_t i = 1; i < poly.size() && !moves; ++i) moves = poly.point(i) != poly.point(0);
    if (!moves) throw InputError(curve_path, "", "the polyline has zero length (all its points coincide)");
    std::vector<Vec3> pts;
    for (std::size_t i = 0; i < poly.size(); ++i) pts.push_back(poly.point(i));
    sampled = sample_polyline(pts, samples);
    curve_kind = "polyline";
  }
  const double read_s = seconds_since(t0);
  auto sink = io::open_sink(xyz, Cloud{}, samples * 10, io::Layout{}, {});
  const Prepared prep = prepare(cloud.cloud, c);
  t0 = Clock::now();
  const auto projected = project_points(cloud.cloud.view(), sampled, prep.params, c.run, prep.index_or_null());
  const auto smoothed = smooth_polyline(projected, lambda);
  const BSplineCurve fitted = interpolate_bspline(smoothed);
  const double work_s = seconds_since(t0);
  t0 = Clock::now();
  json doc;
  doc["samples"] = io::points_json(sampled);
  doc["projected"] = io::points_json(projected);
  doc["smoothed"] = io::points_json(smoothed);
  doc["bspline"] = io::bspline_json(fitted);
  out.write(doc.dump(1) + "\n");
  sink->write(cloud_of(sample_curve(fitted, samples * 10)));
  sink->commit();
  out.commit();
  const double write_s = seconds_since(t0);

  json report;
  report["command"] = "curve";
  report["cloud"] = cloud_path;
  report["curve"] = curve_path;
  report["curve_kind"] = curve_kind;
  report["output"] = output;
  report["sampled_output"] = xyz;
  report["threads"] = threads_of(c.run);
  report["params"] = params_json(prep.params);
  report["samples"] = samples;
  report["smoothing"] = lambda;
  report["points"] = cloud.cloud.size();
  report["seconds"] = seconds_json(read_s, prep, work_s, write_s);
  report_file.write(report);
  if (!c.quiet) std::fprintf(stderr, "curve: %zu samples projected onto %zu points, B-spline with %zu control points\n", samples, cloud.cloud.size(), fitted.control.size());
  return kOk;
}

// The contour of an image (spec §5.4): thresholded pixels as a 2-D cloud, a circle projected onto
// it round after round, a closed B-spline, and the contour drawn over the image.
int cmd_contour(const Args& a) {
  if (!a.positional.empty()) throw UsageError("contour takes no positional arguments");
  const Common c = common_from(a);
  const std::string image_path = required(a, "--image"), output = required(a, "-o");
  const std::string png = value(a, "--png").value_or(with_extension(output, ".png"));
  if (!value(a, "--threshold")) throw UsageError("missing --threshold");
  const double threshold = number(a, "--threshold", 0.0);
  ContourOptions o;
  o.samples = samples_of(a, o.samples);
  o.smoothing = smoothing_of(a);
  o.tolerance = number(a, "--tolerance", o.tolerance);
  if (!(o.tolerance > 0)) throw UsageError("--tolerance expects a number > 0");
  const std::size_t rounds = count(a, "--rounds", static_cast<std::size_t>(o.max_rounds));
  if (rounds < 1 || rounds > 100000) throw UsageError("--rounds expects an integer in [1, 100000]");
  o.max_rounds = static_cast<int>(rounds);
  const auto circle = numbers_of(a, "--circle", 3, "CX,CY,R");
  if (circle && !((*circle)[2] > 0)) throw UsageError("--circle radius must be > 0");
  ReportFile report_file(c.report);
  io::AtomicFile out(output), picture_file(png);  // both fail before the work when unwritable
  auto t0 = Clock::now();
  const io::GreyImage image = io::read_grey_image(image_path);
  const Cloud pixels = io::image_cloud(image, threshold, a.flags.count("--boundary") > 0);
  if (pixels.empty()) throw InputError(image_path, "", "no pixel is at or above the threshold " + std::to_string(threshold));
  const double read_s = seconds_since(t0);
  const Prepared prep = prepare(pixels, c);
  // Default start: the circle about the cloud's bounding box centre through its corners' reach.
  const Bounds b = pixels.bounds();
  const Vec3 centre = circle ? Vec3((*circle)[0], (*circle)[1], 0.0) : Vec3((b.min + b.max) / 2);
  const double radius = circle ? (*circle)[2] : std::max(0.5, 0.5 * (b.max - b.min).head<2>().maxCoeff());
  t0 = Clock::now();
  const ContourResult r = fit_contour(pixels.view(), circle_points(centre, radius, o.samples), prep.params, o, c.run, prep.index_or_null());
  const double work_s = seconds_since(t0);
  t0 = Clock::now();
  io::Picture picture = io::Picture::from_grey(image);
  auto draw = [&](const std::vector<Vec3>& poly, io::Rgb colour) {
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vec3 &p = poly[i], &q = poly[(i + 1) % poly.size()];
      picture.line(p.x(), p.y(), q.x(), q.y(), 1.5, colour);
    }
  };
  draw(r.start, {60, 120, 255});
  draw(sample_curve(r.curve, 8 * o.samples), {255, 40, 40});
  json doc;
  doc["image"] = image_path;
  doc["threshold"] = threshold;
  doc["rounds"] = r.rounds;
  doc["converged"] = r.converged;
  doc["start"] = io::points_json(r.start);
  doc["points"] = io::points_json(r.points);
  doc["bspline"] = io::bspline_json(r.curve);
  picture_file.write(picture.png());
  out.write(doc.dump(1) + "\n");
  picture_file.commit();
  out.commit();
  const double write_s = seconds_since(t0);

  json report;
  report["command"] = "contour";
  report["image"] = image_path;
  report["size"] = {image.width, image.height};
  report["threshold"] = threshold;
  report["pixels"] = pixels.size();
  report["output"] = output;
  report["picture"] = png;
  report["threads"] = threads_of(c.run);
  report["params"] = params_json(prep.params);
  report["rounds"] = r.rounds;
  report["converged"] = r.converged;
  report["changes"] = r.changes;
  report["seconds"] = seconds_json(read_s, prep, work_s, write_s);
  report_file.write(report);
  if (!c.quiet)
    std::fprintf(stderr, "contour: %zu pixels, %d rounds (%s), last change %.3g\n", pixels.size(), r.rounds,
                 r.converged ? "converged" : "round limit", r.changes.empty() ? 0.0 : r.changes.back());
  return kOk;
}

// A generated surface of the demo: its scan and its exact distance function.
struct DemoSurface {
  std::string name;
  std::function<Cloud(std::size_t, double, std::uint64_t)> scan;
  std::function<double(const Vec3&)> distance;
  std::string description;
};

DemoSurface demo_surface(const std::string& name) {
  if (name == "sphere")
    return {name, [](std::size_t n, double sigma, std::uint64_t seed) { return noisy_sphere(n, 1.0, sigma, seed); },
            [](const Vec3& p) { return distance_to_sphere(p, 1.0); }, "sphere of radius 1"};
  if (name == "wave")
    return {name, [](std::size_t n, double sigma, std::uint64_t seed) { return noisy_wave(n, 0.1, sigma, seed); },
            [](const Vec3& p) { return distance_to_wave(p, 0.1); }, "height field z = 0.1 sin 2pi x sin 2pi y on the unit square"};
  throw UsageError("unknown --surface '" + name + "' (known: sphere, wave)");
}

double mean_distance(const Cloud& c, const DemoSurface& surface) {
  double sum = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) sum += surface.distance(c.point(i));
  return c.empty() ? 0.0 : sum / static_cast<double>(c.size());
}

// The main job on a generated default: a noisy scan of a sphere, thinned through the same file
// path as `lsproj thin`, with the error to the true surface before and after.
int cmd_demo(const Args& a) {
  const Common c = common_from(a);
  const std::size_t n = count(a, "--points", 20000);
  const double sigma = number(a, "--noise", 0.01);
  const DemoSurface surface = demo_surface(value(a, "--surface").value_or("sphere"));
  if (n < 2) throw UsageError("--points must be at least 2");
  const std::string dir = value(a, "--out").value_or("lsproj-demo");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir, "cannot create directory: " + ec.message());
  const std::string scan = dir + "/scan.ply", thinned = dir + "/thinned.ply";
  ReportFile report_file(c.report ? c.report : std::optional<std::string>(dir + "/report.json"));

  const Cloud generated = surface.scan(n, sigma, count(a, "--seed", 1));
  io::write_cloud(scan, generated, io::Layout{}, c.chunk);
  json report;
  thin_file(scan, thinned, c, report);
  const Cloud result = io::read_cloud(thinned, c.chunk).cloud;
  const double before = mean_distance(generated, surface), after = mean_distance(result, surface);
  report["demo"] = {{"surface", surface.name}, {"noise_sigma", sigma},
                    {"mean_distance_before", before}, {"mean_distance_after", after}};
  report_file.write(report);
  const auto& p = report["projection"];
  std::printf("demo: %s, %zu points, Gaussian noise sigma %g along the normals\n", surface.description.c_str(), n, sigma);
  std::printf("mean distance to the true surface: before %.6g, after %.6g (%.2fx closer)\n", before, after,
              after > 0 ? before / after : 0.0);
  std::printf("thinned %zu points in %.3f s: %.0f points/s on %d threads (h = %.4g, min-support %zu)\n", n,
              report["seconds"]["project"].get<double>(), p["queries_per_second"].get<double>(), threads_of(c.run),
              report["params"]["h"].get<double>(), report["params"]["min_support"].get<std::size_t>());
  std::printf("files: %s, %s, %s\n", scan.c_str(), thinned.c_str(), (c.report ? *c.report : dir + "/report.json").c_str());
  return kOk;
}

}  // namespace

namespace {
// An interrupted run removes its temporaries, then dies of the signal as it would have.
extern "C" void on_fatal_signal(int sig) {
  io::remove_open_temporaries();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}
}  // namespace

int run(const std::vector<std::string>& argv) {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, on_fatal_signal);
  try {
    if (argv.empty() || argv[0] == "-h" || argv[0] == "--help" || argv[0] == "help") {
      std::fputs(kUsageText, argv.empty() ? stderr : stdout);
      return argv.empty() ? kUsage : kOk;
    }
    const Args a = parse(argv, 1);
    const std::string& cmd = argv[0];
    if (cmd == "info") return cmd_info(a);
    if (cmd == "project") return cmd_project(a);
    if (cmd == "thin") return cmd_thin(a);
    if (cmd == "normals") return cmd_normals(a);
    if (cmd == "register") return cmd_register(a);
    if (cmd == "curve") return cmd_curve(a);
    if (cmd == "contour") return cmd_contour(a);
    if (cmd == "demo") return cmd_demo(a);
    throw UsageError("unknown command '" + cmd + "'");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "lsproj: %s\n%s", e.what(), kUsageText);
    return kUsage;
  } catch (const InputError& e) {
    std::fprintf(stderr, "lsproj: %s\n", e.what());
    return kBadInput;
  } catch (const OutputError& e) {
    std::fprintf(stderr, "lsproj: %s\n", e.what());
    return kCannotWrite;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "lsproj: out of memory\n");
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lsproj: %s\n", e.what());
    return kBadInput;
  }
}

}  // namespace lsproj::cli
