// lsproj info FILE: format, point count, bounds, attributes and spacing of a point file.
#include "ops/info.hpp"
#include "cli/command.hpp"

#include <iostream>

namespace lsproj::cli {

namespace {

int run_info(const Args& a) {
  std::cout << describe_file(a.positional.at(0), std::max<std::size_t>(1, count(a, "--chunk-size", 1 << 16)));
  return 0;
}

}  // namespace

Command add_info(CLI::App& app) {
  Command c;
  c.app = app.add_subcommand("info", "Format, point count, bounds, attributes and spacing of a point file");
  positional(c, "FILE", "the point file (.ply .xyz .txt .pts .csv .las .laz)");
  value_option(c, "--chunk-size", "N", "points per I/O chunk (default 65536)");
  c.run = run_info;
  return c;
}

}  // namespace lsproj::cli
