#include "ops/jobs/context.hpp"

#include "engine/memory.hpp"
#include "engine/out_of_core/temp_storage.hpp"
#include "engine/scheduler.hpp"

#include <lsproj/errors.hpp>

#include <cstdlib>

namespace lsproj {

namespace {

// A positive integer from the environment variable, or 0.
int positive_env(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return 0;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  return (*end == '\0' && n > 0 && n <= 1 << 16) ? static_cast<int>(n) : 0;
}

}  // namespace

JobContext::JobContext(const JobOptions& options) : options_(options) {
  if (options_.chunk_points == 0) throw UsageError("the chunk size must be at least 1 point");
  if (options.threads && *options.threads < 0) throw UsageError("the thread count must not be negative");
  if (options.threads && *options.threads > 0) {
    run_.threads = *options.threads;
    threads_from_ = "threads";
  } else if (const int omp = positive_env("OMP_NUM_THREADS")) {
    run_.threads = omp;
    threads_from_ = "OMP_NUM_THREADS";
  } else if (const int slurm = positive_env("SLURM_CPUS_PER_TASK")) {
    run_.threads = slurm;
    threads_from_ = "SLURM_CPUS_PER_TASK";
  } else {
    threads_from_ = options.threads ? "threads" : "hardware";
  }
  run_.threads = thread_count(run_);
  limit_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                 static_cast<std::size_t>(run_.threads));
  run_.block_size = std::max<std::size_t>(1, options.block_size);
  run_.exact = options.exact;
  run_.cancel = options.cancel;
  run_.progress = progress("projecting");
  memory_budget_ =
      options.memory_budget > 0
          ? options.memory_budget
          : static_cast<std::size_t>(kDefaultMemoryShare * static_cast<double>(physical_memory_bytes()));
}

JobContext::~JobContext() = default;

std::string JobContext::temp_dir_for(const std::string& output) const {
  return lsproj::temp_dir_for(options_.temp_dir, output);
}

std::function<void(std::size_t, std::size_t)> JobContext::progress(const std::string& stage) const {
  if (!options_.progress) return {};
  return [report = options_.progress, stage](std::size_t done, std::size_t total) {
    report(stage, done, total);
  };
}

void JobContext::check_cancel() const {
  if (run_.cancelled()) throw Cancelled();
}

std::size_t parse_memory_size(const std::string& text) {
  return parse_size(text.c_str());
}

}  // namespace lsproj
