// What every subcommand shares: its options as given (Args), the option groups several commands
// take (projection parameters, run options), their conversion with usage errors, and the stages
// between reading and projecting.
#pragma once

#include "engine/index.hpp"
#include "engine/out_of_core_index.hpp"
#include "engine/params.hpp"
#include "io/format.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/cloud.hpp>
#include <lsproj/errors.hpp>
#include <lsproj/params.hpp>

#include <CLI/CLI.hpp>

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lsproj::cli {

using UsageError = lsproj::UsageError;

// The options of one command line as given, by their long name ("-o" for the output).
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;
  std::vector<std::string> projection_keys;  // the keys add_projection_options registered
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
// What the commands that run out of core and on clusters add (thin, project): --temp, and --plan
// and --part, one part of a job planned by `planned` ("'lsproj plan' (no INPUT, no -o)").
void add_out_of_core_options(Command& c, const std::string& planned);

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

// The stages between reading and projecting, shared by the commands that project: the cloud's index
// (with --exact too: the direct evaluation runs on its points) and the parameters resolved against
// the cloud, whose estimates reuse that index.
struct Prepared {
  std::optional<SpatialIndex> index;
  ResolvedParams params;
  std::size_t estimated_bytes = 0;  // the job's estimated peak (engine/memory.hpp)
  const SpatialIndex* index_or_null() const { return index ? &*index : nullptr; }
};
class StageTimer;
// `queries`: separate query points (project), counted in the memory estimate.
Prepared prepare(const Cloud& cloud, const Common& c, StageTimer& timer, std::size_t queries = 0);

// --direction X,Y,Z of DP (non-zero), or nullopt: PointLSP.
std::optional<Vec3> direction_from(const Args& a);

// Bytes of attributes a point of the cloud holds (its schema's columns).
std::size_t attribute_bytes_of(const Cloud& cloud);
// Whether a job may leave memory when its estimate crosses --memory: the fast path with a budget.
inline bool may_go_out_of_core(const Common& c) {
  return !c.exact && c.memory_budget > 0;
}

// A file's points as read: in memory while fits(points, attribute bytes per point) holds for the
// in-memory job (and the run is not --exact), else spilled to temporary files under temp_dir from
// the chunk that crossed it on. InputError where the file holds no points.
struct ReadInput {
  io::LoadedCloud loaded;             // the points (none once spilled); the schema and layout always
  std::unique_ptr<PointSpill> spill;  // finished where set
  std::size_t size() const { return spill ? spill->size() : loaded.cloud.size(); }
  // Moves the points in memory into a new spill (not finished).
  void spill_loaded(const std::string& temp_dir);
};
ReadInput read_within_budget(const std::string& input, const Common& c, const std::string& temp_dir,
                             const std::function<bool(std::size_t, std::size_t)>& fits);

// The stages an out-of-core job starts with: the spilled cloud's index built out of core (subtrees
// of at most subtree_points points, on --threads) and the parameters resolved against it, every
// mapped page dropped afterwards.
struct SpilledIndex {
  SpatialIndex index;
  ResolvedParams params;
  OutOfCoreBuildStats build;
};
SpilledIndex index_spill(PointSpill& spill, std::size_t subtree_points, const Common& c, StageTimer& timer);

// What one pass over a file learns without keeping its points: its schema, point count, bounds and
// layout (complete only at the end: a LAS file's EVLRs follow its points).
struct FileSummary {
  Cloud schema;
  std::uint64_t points = 0;
  Bounds bounds;
  io::Layout layout;
};
FileSummary summarize_file(const std::string& path, std::size_t chunk);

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
// emit_point_bytes: what a result put back into input order costs (thin's moved point by default).
OutOfCorePlan out_of_core_plan(std::size_t points, const Common& c,
                               std::size_t emit_point_bytes = kEmitPointBytes);
// The output of thin from moved points in input order: the input read again chunk by chunk, each
// point replaced, through the sink (committed at the end); InputError where the input changed.
void write_thinned(const std::string& input, io::ChunkSink& sink, std::size_t n, MovedInInputOrder& moved,
                   const Common& c);

// project's output from its results in query order (records of ops/project_out_of_core.hpp), a
// chunk at a time through the sink (committed at the end).
void write_projections(io::ChunkSink& sink, InputOrder& results, std::size_t chunk);
// project's output rows: p*, nx ny nz, t, iterations, support, stop (projection_cloud({}): the schema).
Cloud projection_cloud(const std::vector<Projection>& results);
// Part I of a planned job (thin --plan, project --plan; `command` names which): the part from
// --part, else from SLURM_ARRAY_TASK_ID; the inputs, output and projection options are the plan's.
void run_planned_part(const Args& a, const Common& c, const std::string& command, RunReport& report,
                      StageTimer& timer);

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
Command add_translate(CLI::App& app);

}  // namespace lsproj::cli
