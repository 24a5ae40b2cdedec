// lsproj info FILE: format, point count, bounds, attributes and spacing of a point file.
#include "ops/info.hpp"
#include "cli/command.hpp"

#include <iostream>
#include <memory>

namespace lsproj::cli {

namespace {

struct InfoArgs {
  std::string file;
  std::size_t chunk_size = 1 << 16;
};

}  // namespace

Command add_info(CLI::App& app) {
  auto a = std::make_shared<InfoArgs>();
  Command c;
  c.app = app.add_subcommand("info", "Format, point count, bounds, attributes and spacing of a point file");
  c.app->add_option("FILE", a->file, "the point file (.ply .xyz .txt .pts .csv .las .laz)")->required();
  c.app->add_option("--chunk-size", a->chunk_size, "points per I/O chunk (default 65536)")
      ->type_name("N")
      ->check(kPositive);
  c.run = [a] {
    std::cout << describe_file(a->file, a->chunk_size);
    return 0;
  };
  return c;
}

}  // namespace lsproj::cli
