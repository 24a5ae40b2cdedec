// lsproj info FILE: format, point count, bounds, attributes and spacing of a point file.
#include "cli/command.hpp"
#include "engine/spacing.hpp"
#include "io/text.hpp"

#include <iostream>

namespace lsproj::cli {

namespace {

int run_info(const Args& a) {
  const std::string path = a.positional.at(0);
  const auto loaded = io::read_cloud(path, std::max<std::size_t>(1, count(a, "--chunk-size", 1 << 16)));
  const Cloud& c = loaded.cloud;
  const auto b = c.bounds();
  std::cout << "file: " << path << "\n";
  std::cout << "format: " << io::describe(loaded.layout) << "\n";
  std::cout << "points: " << c.size() << "\n";
  if (!b.empty) {
    std::string line = "bounds: min";
    for (int k = 0; k < 3; ++k) io::append_double(line += ' ', b.min[k]);
    line += "  max";
    for (int k = 0; k < 3; ++k) io::append_double(line += ' ', b.max[k]);
    std::cout << line << "\n";
    std::cout << "diagonal: " << b.diagonal() << "\n";
  }
  std::cout << "attributes:";
  if (c.attributes.empty()) std::cout << " (none)";
  for (const auto& at : c.attributes) std::cout << " " << at.name() << ":" << name_of(at.type());
  std::cout << "\n";
  std::cout << "spacing: " << estimate_spacing(c.view())
            << " (median distance to the nearest distinct neighbour, sampled)\n";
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
