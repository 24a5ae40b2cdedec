// What every subcommand shares: its options as given (Args), the option groups several commands
// take (projection parameters, run options), their conversion with usage errors, and the stages
// between reading and projecting.
#pragma once

#include "engine/index.hpp"
#include "engine/params.hpp"
#include "io/format.hpp"

#include <lsproj/cloud.hpp>
#include <lsproj/params.hpp>

#include <CLI/CLI.hpp>

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lsproj {
class MovedInInputOrder;
struct OutOfCorePlan;
}  // namespace lsproj

namespace lsproj::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The options of one command line as given, by their long name ("-o" for the output).
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
  bool has(const std::string& key) const { return values.count(key) > 0; }
  bool flag(const std::string& key) const { return flags.count(key) > 0; }
};

// A subcommand: its CLI11 app (options registered into `args`) and what runs it once parsed.
struct Command {
  CLI::App* app = nullptr;
  std::shared_ptr<Args> args = std::make_shared<Args>();
  std::function<int(const Args&)> run;
};

// Registers a value option ("--name,-n" style names; the first long name is its key) or a flag.
CLI::Option* value_option(Command& c, const std::string& names, const std::string& type,
                          const std::string& help);
CLI::Option* flag_option(Command& c, const std::string& names, const std::string& help);
CLI::Option* positional(Command& c, const std::string& name, const std::string& help);

// The option groups: projection parameters (--fit, --scale, ...) and how the run goes (--threads,
// --exact, --chunk-size, --report, --quiet, ...).
void add_projection_options(Command& c);
void add_run_options(Command& c);

// Conversions, each a UsageError naming the option where the value is wrong.
double number(const Args& a, const std::string& key, double fallback);
std::size_t count(const Args& a, const std::string& key, std::size_t fallback);
std::optional<std::string> value(const Args& a, const std::string& key);
std::string required(const Args& a, const std::string& key);
// A comma-separated list of `n` finite numbers ("X,Y,Z"), or nullopt when the option is absent.
std::optional<std::vector<double>> numbers_of(const Args& a, const std::string& key, std::size_t n,
                                              const char* form);

// The run of a projecting command: parameters, run options and reporting.
struct Common {
  Params params;
  RunOptions run;
  std::size_t chunk = 1 << 16;
  std::optional<std::string> report;
  bool quiet = false;
  bool exact = false;
  std::string threads_from;       // "--threads", "OMP_NUM_THREADS", "SLURM_CPUS_PER_TASK" or "hardware"
  std::size_t memory_budget = 0;  // bytes: --memory, else kDefaultMemoryShare of physical memory (0: unknown)
  std::string temp_dir;           // --temp (empty: beside the output)
};
// The progress line of one stage on stderr ("indexing 3 / 16 (19%), 4.1 s, 18 s left"): empty with
// --quiet or where stderr is not a terminal. total = 0: a count without a total.
std::function<void(std::size_t, std::size_t)> progress_line(const Common& c, const char* stage);
// "1.50 GiB"
std::string gigabytes(std::size_t bytes);
// The share of physical memory a job may plan for when --memory is not given.
inline constexpr double kDefaultMemoryShare = 0.9;
Common common_from(const Args& a);

// The stages between reading and projecting, shared by the commands that project: the fast path's
// index (none with --exact) and the parameters resolved against the cloud, whose estimates reuse
// that index when there is one.
struct Prepared {
  std::optional<SpatialIndex> index;
  ResolvedParams params;
  std::size_t estimated_bytes = 0;  // the job's estimated peak (engine/memory.hpp)
  const SpatialIndex* index_or_null() const { return index ? &*index : nullptr; }
};
class StageTimer;
// `queries`: separate query points (project), counted in the memory estimate.
Prepared prepare(const Cloud& cloud, const Common& c, StageTimer& timer, std::size_t queries = 0);

// A whole file that must hold points (InputError otherwise).
io::LoadedCloud load_nonempty(const std::string& path, std::size_t chunk);
// --samples (within [4, 10^7]) and --smooth (>= 0) of curve and contour.
std::size_t samples_of(const Args& a, std::size_t fallback);
double smoothing_of(const Args& a);
// The path beside `path` with its extension replaced ("out.json" -> "out.xyz").
std::string with_extension(const std::string& path, const std::string& ext);

class RunReport;
// Reads, thins and writes one file, filling `report` (thin and demo).
void thin_file(const std::string& input, const std::string& output, const Common& c, RunReport& report,
               StageTimer& timer);
// The out-of-core plan of a job over `points` points within --memory (ops/thin_out_of_core.hpp);
// UsageError naming the smallest budget that works where there is none.
OutOfCorePlan out_of_core_plan(std::size_t points, const Common& c);
// The output of thin from moved points in input order: the input read again chunk by chunk, each
// point replaced, through the sink (committed at the end); InputError where the input changed.
void write_thinned(const std::string& input, io::ChunkSink& sink, std::size_t n, MovedInInputOrder& moved,
                   const Common& c);

// The subcommands, one file each.
Command add_info(CLI::App& app);
Command add_project(CLI::App& app);
Command add_thin(CLI::App& app);
Command add_normals(CLI::App& app);
Command add_register(CLI::App& app);
Command add_curve(CLI::App& app);
Command add_contour(CLI::App& app);
Command add_demo(CLI::App& app);
Command add_plan(CLI::App& app);
Command add_merge(CLI::App& app);

}  // namespace lsproj::cli
