// The file jobs of <lsproj/jobs.hpp> as steps into a record and timer that the caller owns, for
// commands that run a job as part of more (demo thins the scan it generated and adds its error).
#pragma once

#include "ops/jobs/context.hpp"
#include "ops/jobs/report.hpp"

#include <lsproj/jobs.hpp>

#include <optional>
#include <string>

namespace lsproj {

void thin_job(const std::string& input, const std::string& output, const Params& params,
              const JobContext& job, JobRecord& record, StageTimer& timer);

// Part `part` of the plan in plan_dir; `projects`, where set, is the kind of plan the caller runs
// (UsageError for the other kind, naming the command that runs it).
void part_job(const std::string& plan_dir, std::size_t part, std::optional<bool> projects,
              const JobContext& job, JobRecord& record, StageTimer& timer);

// The part a task runs where none is given: SLURM_ARRAY_TASK_ID; UsageError where it is not set.
std::size_t part_from_environment(const std::string& command);

}  // namespace lsproj
