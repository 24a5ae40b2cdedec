// Outputs with explicit parameters keep their bytes across refactoring: each run below is hashed and
// compared with the hash of the file the same command wrote at 5346843, before the library took over
// the CLI's jobs (issue 41). The automatic defaults are not pinned here: they may change, and are
// measured (docs/fit.md); explicit parameters must not.
#include "io/format.hpp"
#include "io/las.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

using namespace lsproj;
using lsproj::test::read_bytes;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;

namespace {

// FNV-1a, 64 bits: enough to tell two files apart, and nothing to install.
std::uint64_t fnv1a(const std::string& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : bytes) h = (h ^ c) * 0x100000001b3ull;
  return h;
}

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// The scan of every run: a noisy wave (the project's own generator) as binary PLY with an attribute,
// and as LAS 1.2 point format 3.
void write_inputs(const std::string& dir) {
  Cloud c = noisy_wave(1500, 0.1, 0.004, 3);
  const std::size_t red = c.add_attribute("red", ScalarType::u8);
  for (std::size_t i = 0; i < c.size(); ++i) c.attributes[red].set(i, static_cast<double>(i % 256));
  io::write_cloud(dir + "/scan.ply", c, io::Layout{});
  io::write_cloud(dir + "/queries.xyz", noisy_wave(700, 0.1, 0.01, 4), io::Layout{});
  Cloud l = noisy_wave(1500, 0.1, 0.004, 3);
  for (const auto& [name, type] : io::las_fields(3)) l.add_attribute(name, type);
  const double scale[3] = {1e-6, 1e-6, 1e-6}, offset[3] = {0.5, 0.5, 0.0};
  auto sink = io::open_las_sink(dir + "/scan.las", io::las_layout(2, 3, 0, scale, offset), l, l.size());
  io::write_chunks(*sink, l);
}

struct Pinned {
  std::vector<std::string> args;  // INPUT and OUTPUT as {in} and {out}
  std::string output;             // its extension
  std::string hash;
};

}  // namespace

TEST_CASE("thin, project and normals with explicit parameters write the bytes they wrote before") {
  const auto dir = temp_dir("unchanged");
  write_inputs(dir);
  const std::string ply = dir + "/scan.ply", las = dir + "/scan.las", queries = dir + "/queries.xyz";
  const std::vector<Pinned> runs = {
      {{"thin", ply, "--fit", "quadric", "--scale", "0.03", "--min-support", "24", "--fit-scales", "3"},
       "ply",
       "46edb7758aceeb48"},
      {{"thin", las, "--fit", "mean", "--scale-factor", "3", "--min-support", "16", "--eps", "1e-5"},
       "las",
       "38c51ee71589ace5"},
      {{"thin", ply, "--preset", "paper", "--scale", "0.05"}, "ply", "5553ab088b4b1045"},
      {{"thin", ply, "--fit", "quadric", "--scale", "0.04", "--min-support", "0", "--fit-scales", "1",
        "--exact"},
       "ply",
       "f00912894f36d0bc"},
      {{"project", "--cloud", ply, "--queries", queries, "--fit", "quadric", "--scale", "0.04",
        "--min-support", "32"},
       "ply",
       "68bbec52f73ade25"},
      {{"project", "--cloud", las, "--queries", queries, "--direction", "0,0,1", "--preset", "paper",
        "--scale", "0.05"},
       "csv",
       "9cadf58af09e7783"},
      {{"normals", ply, "--fit", "quadric", "--scale", "0.03", "--min-support", "24"},
       "ply",
       "a0b68493fc7a22a8"},
  };
  int k = 0;
  for (const Pinned& run : runs) {
    std::vector<std::string> args = run.args;
    const std::string out = dir + "/out" + std::to_string(k++) + "." + run.output;
    args.insert(args.end(), {"-o", out, "--quiet", "--threads", "2"});
    REQUIRE(run_cli(args) == 0);
    const std::string got = hex(fnv1a(read_bytes(out)));
    CAPTURE(args);
    CHECK(got == run.hash);
  }
}
