// The report of a job or command: the JSON document (command, inputs, parameters, counts, seconds
// per stage, peak memory) opened before the work so that an unwritable path fails fast, and the
// timer of its stages.
#pragma once

#include "engine/fast_path/fast_lsp.hpp"
#include "engine/out_of_core/out_of_core_index.hpp"
#include "io/atomic_file.hpp"
#include "ops/params_json.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/jobs.hpp>
#include <lsproj/params.hpp>
#include <lsproj/projection.hpp>

#include <chrono>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace lsproj {

class JobContext;

// Seconds per named stage, in the order the stages first ran.
class StageTimer {
 public:
  template <class F>
  decltype(auto) time(const std::string& stage, F&& work) {
    const auto t0 = std::chrono::steady_clock::now();
    struct Record {  // adds the time however `work` ends
      StageTimer& timer;
      const std::string& stage;
      std::chrono::steady_clock::time_point t0;
      ~Record() {
        timer.add(stage, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
    } record{*this, stage, t0};
    return work();
  }
  void add(const std::string& stage, double seconds);
  double operator[](const std::string& stage) const;
  json to_json() const;  // every stage, then "total"

 private:
  std::vector<std::pair<std::string, double>> seconds_;
};

class JobRecord {
 public:
  // `path`: the report file, if any (empty: none). Sets "command" first.
  JobRecord(const std::string& command, const std::string& path);
  json& operator[](const char* key) { return doc_[key]; }
  const json& doc() const { return doc_; }
  // "threads" (and where their count came from), "params" as resolved and "memory" (the budget and
  // the job's estimated peak; finish adds the measured one).
  void set_prepared(const JobContext& job, const EngineParams& params, std::size_t estimated_bytes);
  void set_threads(const JobContext& job);
  // "projection": the results' counts, throughput over `seconds`, the fast path's statistics.
  void set_projection(const RunStats& stats, double seconds, bool exact, const FastCounters& fast);
  // "out_of_core": how an out-of-core job went (its tree, plan, temporary traffic and far reads).
  void set_out_of_core(const OutOfCoreBuildStats& build, const OutOfCorePlan& plan,
                       const std::string& temp_dir, const FarReads& far);
  // Adds "seconds" and the peak resident memory, and writes the file (when one was asked for).
  void finish(const StageTimer& timer);
  // The job's report once finished: params, stats and points as set, and the document.
  JobReport result() const;

 private:
  json doc_;
  std::optional<io::AtomicFile> file_;
  EngineParams params_;
  RunStats stats_;
};

}  // namespace lsproj
