// What every subcommand shares: its options as given (Args), the option groups several commands
// take (projection parameters, run options), their conversion with usage errors, and the stages
// between reading and projecting.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/errors.hpp>
#include <lsproj/jobs.hpp>
#include <lsproj/params.hpp>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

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

// The run of a command: its parameters and the job's options (threads, budget, report, progress).
struct Common {
  Params params;
  JobOptions job;
  bool quiet = false;
};
// The options of a command as parameters and job options (a progress line on stderr where it is a
// terminal and the run is not --quiet).
Common common_from(const Args& a);
// The job's report document (JobReport::json).
nlohmann::ordered_json report_of(const JobReport& r);
// "thin: 20000 queries, h = ..., ... (converged ..., max-iters ..., min-support ...)" on stderr.
void print_summary(const Common& c, const nlohmann::ordered_json& report);

// --direction X,Y,Z of DP (non-zero), or nullopt: PointLSP.
std::optional<Vec3> direction_from(const Args& a);
// --samples (within [4, 10^7]) and --smooth (>= 0) of curve and contour.
std::size_t samples_of(const Args& a, std::size_t fallback);
double smoothing_of(const Args& a);
// The path beside `path` with its extension replaced ("out.json" -> "out.xyz").
std::string with_extension(const std::string& path, const std::string& ext);
// Part I of a planned job (thin --plan, project --plan; `command` names which): the part from
// --part, else from SLURM_ARRAY_TASK_ID; the inputs, output and projection options are the plan's.
int run_planned_part(const Args& a, const Common& c, const std::string& command);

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
