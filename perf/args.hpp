// The benchmarks' command-line values.
#pragma once

#include <cstddef>
#include <sstream>
#include <string>
#include <vector>

namespace lsproj::perf {

// "10000000,30000000" -> {10000000, 30000000}
inline std::vector<std::size_t> counts_of(const std::string& list) {
  std::vector<std::size_t> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(std::stoull(item));
  return out;
}

// "0.002,0.01" -> {0.002, 0.01}
inline std::vector<double> numbers_of(const std::string& list) {
  std::vector<double> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(std::stod(item));
  return out;
}

}  // namespace lsproj::perf
