// The errors lsproj throws, all under lsproj::Error. Those of the readers and writers (and of every call
// that reads or writes a file) name the file, the position where one is known, and the problem. The CLI
// maps them to exit codes (2 usage, 3 bad input, 4 cannot write).
#pragma once

#include <stdexcept>
#include <string>

namespace lsproj {

// What every error lsproj throws on purpose derives from: catch this one for them all.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An input file that cannot be read as what it claims to be (the CLI's exit 3).
class InputError : public Error {
 public:
  // position: "line 12", "byte 4096", "vertex 7", ... (may be empty)
  InputError(const std::string& file, const std::string& position, const std::string& problem);
};

// An output that cannot be written (the CLI's exit 4).
class OutputError : public Error {
 public:
  OutputError(const std::string& file, const std::string& problem);
};

// Options or parameters that do not make a valid call (the CLI's exit 2).
class UsageError : public Error {
 public:
  using Error::Error;
};

// A run stopped because its cancel flag was set (RunOptions::cancel, JobOptions::cancel): a job
// leaves no output behind, as for any other error.
class Cancelled : public Error {
 public:
  Cancelled();
};

}  // namespace lsproj
