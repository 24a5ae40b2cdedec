// The public one-call reading and writing (<lsproj/io.hpp>).
#include <lsproj/lsproj.hpp>

#include "support.hpp"

#include <doctest/doctest.h>

using namespace lsproj;

TEST_CASE("read and write keep a file's encoding, a plain cloud gets a fresh one") {
  const std::string dir = test::temp_dir("public_io");
  test::write_bytes(
      dir + "/in.ply",
      "ply\nformat ascii 1.0\ncomment kept\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nend_header\n0 0 0 7\n1 2 3 9\n");
  PointFile file = read(dir + "/in.ply");
  REQUIRE(file.cloud.size() == 2);
  REQUIRE(file.cloud.find("red"));
  write(dir + "/same.ply", file);
  CHECK(test::read_bytes(dir + "/same.ply") == test::read_bytes(dir + "/in.ply"));
  write(dir + "/plain.xyz", file.cloud);
  CHECK(read(dir + "/plain.xyz").cloud.size() == 2);
  CHECK_THROWS_AS(read(dir + "/missing.ply"), InputError);
  CHECK_THROWS_AS(write(dir + "/no/such/dir/out.ply", file), OutputError);
  CHECK(std::string(kVersion) == LSPROJ_VERSION_STRING);
}
