// The lsproj command line: subcommands info, project, thin and demo over the library, with the
// common options and the exit-code contract (0 ok, 2 usage, 3 bad input, 4 cannot write).
#pragma once

#include <string>
#include <vector>

namespace lsproj::cli {

enum ExitCode { kOk = 0, kUsage = 2, kBadInput = 3, kCannotWrite = 4 };

// Runs one command line (args without the program name); prints results to stdout and errors,
// prefixed "lsproj: ", to stderr. Returns the exit code.
int run(const std::vector<std::string>& args);

}  // namespace lsproj::cli
