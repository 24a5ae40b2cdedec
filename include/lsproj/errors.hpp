// Errors of the readers and writers (and of every call that reads or writes a file): each names the file, the
// position where one is known, and the problem. The CLI maps them to exit codes (3 bad input, 4 cannot
// write).
#pragma once

#include <stdexcept>
#include <string>

namespace lsproj {

class InputError : public std::runtime_error {
 public:
  // position: "line 12", "byte 4096", "vertex 7", ... (may be empty)
  InputError(const std::string& file, const std::string& position, const std::string& problem);
};

class OutputError : public std::runtime_error {
 public:
  OutputError(const std::string& file, const std::string& problem);
};

}  // namespace lsproj
