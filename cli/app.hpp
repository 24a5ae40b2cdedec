// The lsproj command line: one subcommand per file in cli/ (info, project, thin, normals, register,
// curve, contour, demo) on CLI11, with the exit-code contract (0 ok, 2 usage, 3 bad input, 4 cannot
// write).
#pragma once

#include <string>
#include <vector>

namespace lsproj::cli {

enum ExitCode { kOk = 0, kUsage = 2, kBadInput = 3, kCannotWrite = 4 };

// Runs one command line (args without the program name); prints results to stdout and errors,
// prefixed "lsproj: ", to stderr. Returns the exit code.
int run(const std::vector<std::string>& args);

}  // namespace lsproj::cli
