// The head of a benchmark's JSON record under perf/results/: what ran, on which code, when, on how
// many threads. The commit comes from LSPROJ_COMMIT (the scripts set it from git).
#pragma once

#include <nlohmann/json.hpp>
#include <tbb/info.h>

#include <cstdlib>
#include <ctime>
#include <string>

namespace lsproj::perf {

inline std::string now_utc() {
  char buf[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

inline nlohmann::ordered_json record_head(const std::string& benchmark, int argc, char** argv) {
  std::string command = "perf/" + benchmark;
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  const char* commit = std::getenv("LSPROJ_COMMIT");
  return {{"benchmark", benchmark}, {"command", command}, {"commit", commit ? commit : "unknown"}, {"date", now_utc()},
          {"threads", tbb::info::default_concurrency()}};
}

}  // namespace lsproj::perf
