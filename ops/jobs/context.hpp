// A job's options resolved once, before its work: the threads (and where their count came from),
// the memory budget, the run options every projection takes (cancel flag and progress included),
// and TBB limited to those threads for the job's lifetime (the readers' parallel decoding runs in no
// arena of its own).
#pragma once

#include <lsproj/jobs.hpp>
#include "io/format.hpp"

#include <tbb/global_control.h>

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

namespace lsproj {

class JobContext {
 public:
  explicit JobContext(const JobOptions& options);
  ~JobContext();
  JobContext(const JobContext&) = delete;
  JobContext& operator=(const JobContext&) = delete;

  const JobOptions& options() const { return options_; }
  // threads resolved (never 0), exact, block size, the cancel flag and the "projecting" progress.
  const RunOptions& run() const { return run_; }
  int threads() const { return run_.threads; }
  // "threads" (JobOptions::threads), "OMP_NUM_THREADS", "SLURM_CPUS_PER_TASK" or "hardware".
  const std::string& threads_from() const { return threads_from_; }
  std::size_t memory_budget() const { return memory_budget_; }
  std::size_t chunk() const { return options_.chunk_points; }
  // How the job's cloud is read (the E57 scan).
  io::ReadOptions read_options() const { return {options_.scan}; }
  // Where the temporaries of a job writing `output` go.
  std::string temp_dir_for(const std::string& output) const;
  // Whether the job may leave memory when its estimate crosses the budget: the fast path only.
  bool may_go_out_of_core() const { return !options_.exact && memory_budget_ > 0; }
  // The progress of `stage` as (done, total), or an empty function where none was asked for.
  std::function<void(std::size_t, std::size_t)> progress(const std::string& stage) const;
  // Throws Cancelled once the cancel flag is set.
  void check_cancel() const;

 private:
  JobOptions options_;
  RunOptions run_;
  std::string threads_from_;
  std::size_t memory_budget_ = 0;
  std::unique_ptr<tbb::global_control> limit_;
};

}  // namespace lsproj
