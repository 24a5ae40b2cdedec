// What every subcommand shares: the option groups several commands take, each bound to the members
// of a typed struct (projection parameters, run options, a planned part), their conversion to the
// library's Params and JobOptions with usage errors, and the summary lines.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/errors.hpp>
#include <lsproj/jobs.hpp>
#include <lsproj/params.hpp>
#include "ops/param_options.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace lsproj::cli {

using UsageError = lsproj::UsageError;

// A subcommand: its CLI11 app, whose options are bound to the members of the command's own struct,
// and what runs it once parsed.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

// Values the parser checks before a command runs (a ParseError names the option: exit 2).
extern const CLI::Validator kFinite;    // a finite number
extern const CLI::Validator kCount;     // an integer >= 0
extern const CLI::Validator kPositive;  // an integer >= 1

// The projection parameters as given (ops/param_options.hpp).
using ProjectionArgs = ParamOptions;

// How the run goes.
struct RunArgs {
  std::optional<int> threads;
  bool exact = false, quiet = false;
  std::size_t block_size = 256, chunk_size = 65536;
  std::optional<std::string> memory, report, temp;
  std::optional<std::size_t> scan;
  // The job's options: threads, budget, report, and a progress line on stderr where it is a terminal
  // and the run is not --quiet.
  JobOptions job() const;
};

// One part of a planned job (thin --plan, project --plan).
struct PartArgs {
  std::optional<std::string> plan;
  std::optional<std::size_t> part;
};

void add_projection_options(CLI::App& app, ProjectionArgs& p);
// --threads, --exact, --block-size, --chunk-size, --memory, --report, --quiet.
void add_run_options(CLI::App& app, RunArgs& r);
// --scan N: the one scan of an E57 cloud read (the commands that read a cloud from a file).
void add_scan_option(CLI::App& app, RunArgs& r);
// What the commands that run out of core and on clusters add (thin, project): --temp, and --plan
// and --part, one part of a job planned by `planned` ("'lsproj plan' (no INPUT, no -o)").
void add_out_of_core_options(CLI::App& app, RunArgs& r, PartArgs& part, const std::string& planned);

// The run of a command: its parameters and the job's options.
struct Common {
  Params params;
  JobOptions job;
  bool quiet = false;
};
Common common_from(const ProjectionArgs& p, const RunArgs& r);

// The job's report document (JobReport::json).
nlohmann::ordered_json report_of(const JobReport& r);
// "thin: 20000 queries, h = ..., ... (converged ..., max-iters ..., min-support ...)" on stderr.
void print_summary(const Common& c, const nlohmann::ordered_json& report);

// A comma-separated list of `n` finite numbers ("X,Y,Z") given to `option`, or nullopt when unset.
std::optional<std::vector<double>> numbers_of(const std::optional<std::string>& text,
                                              const std::string& option, std::size_t n, const char* form);
// --direction X,Y,Z of DP (non-zero), or nullopt: PointLSP.
std::optional<Vec3> direction_from(const std::optional<std::string>& text);
// Part I of a planned job (`command`: thin or project): the part from --part, else from
// SLURM_ARRAY_TASK_ID; `given` names the options given that the plan fixes (refused).
int run_planned_part(const PartArgs& part, const Common& c, const std::string& command,
                     const std::vector<std::string>& given);

// The subcommands, one file each.
Command add_info(CLI::App& app);
Command add_project(CLI::App& app);
Command add_thin(CLI::App& app);
Command add_normals(CLI::App& app);
Command add_register(CLI::App& app);
Command add_curve(CLI::App& app);
Command add_contour(CLI::App& app);
Command add_surface(CLI::App& app);
Command add_demo(CLI::App& app);
Command add_plan(CLI::App& app);
Command add_merge(CLI::App& app);
Command add_translate(CLI::App& app);

}  // namespace lsproj::cli
