// The head of a benchmark's JSON record under perf/results/: what ran, on which code, when, on how
// many threads, and the kernels' instruction set (a job's speed against a peer's differs between
// AVX2 and AVX-512 machines). The commit comes from LSPROJ_COMMIT (the scripts set it from git).
#pragma once

#include "kernels/weights.hpp"

#include <tbb/info.h>
#include <nlohmann/json.hpp>

#include <sys/utsname.h>

#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>

namespace lsproj::perf {

inline std::string now_utc() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// "CPU model, N hardware threads, kernel machine" of the machine the benchmark runs on.
inline std::string machine() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpuinfo, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  utsname u{};
  uname(&u);
  return model + ", " + std::to_string(tbb::info::default_concurrency()) + " hardware threads, " + u.sysname +
         " " + u.machine;
}

inline nlohmann::ordered_json record_head(const std::string& benchmark, int argc, char** argv) {
  std::string command = "perf/" + benchmark;
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  const char* commit = std::getenv("LSPROJ_COMMIT");
  return {{"benchmark", benchmark},
          {"command", command},
          {"commit", commit ? commit : "unknown"},
          {"date", now_utc()},
          {"machine", machine()},
          {"kernels", kernels::kernel_isa()},
          {"threads", tbb::info::default_concurrency()}};
}

// Writes the record: the head, then `rows` (the benchmark's numbers) under "rows".
inline void write_record(const std::string& path, const std::string& benchmark, int argc, char** argv,
                         const nlohmann::ordered_json& rows) {
  nlohmann::ordered_json record = record_head(benchmark, argc, argv);
  record["rows"] = rows;
  std::ofstream(path) << record.dump(2) << "\n";
}

}  // namespace lsproj::perf
