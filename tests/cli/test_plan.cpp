// A planned job (lsproj plan, thin --plan --part, merge) against one process: the merged output has
// the bytes of `lsproj thin`, a part rerun changes nothing, and the merge refuses missing parts,
// parts of another plan and a changed input.
#include "io/format.hpp"
#include "io/las.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>

using namespace lsproj;
using lsproj::test::exists;
using lsproj::test::read_bytes;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;
using lsproj::test::write_bytes;

namespace {

void write_scans(const std::string& dir) {
  Cloud c = noisy_wave(30000, 0.1, 0.003, 7);
  const std::size_t red = c.add_attribute("red", ScalarType::u8);
  for (std::size_t i = 0; i < c.size(); ++i) c.attributes[red].set(i, static_cast<double>(i % 256));
  io::write_cloud(dir + "/scan.ply", c, io::Layout{});
  Cloud l = noisy_wave(30000, 0.1, 0.003, 7);
  for (const auto& [name, type] : io::las_fields(1)) l.add_attribute(name, type);
  const double scale[3] = {1e-6, 1e-6, 1e-6}, offset[3] = {0.5, 0.5, 0.0};
  auto sink = io::open_las_sink(dir + "/scan.las", io::las_layout(2, 1, 0, scale, offset), l, l.size());
  io::write_chunks(*sink, l);
}

int run_parts(const std::string& plan, int parts, const std::string& command = "thin") {
  for (int p = 0; p < parts; ++p)
    if (const int rc = run_cli({command, "--plan", plan, "--part", std::to_string(p), "--quiet"}); rc != 0)
      return rc;
  return 0;
}

}  // namespace

TEST_CASE("plan, parts, merge: the bytes of one thin, in PLY and LAS, a rerun part changes nothing") {
  const auto dir = temp_dir("cli_plan");
  write_scans(dir);
  for (const std::string ext : {"ply", "las"}) {
    CAPTURE(ext);
    const std::string in = dir + "/scan." + ext, single = dir + "/single." + ext,
                      merged = dir + "/merged." + ext, plan = dir + "/plan-" + ext;
    REQUIRE(run_cli({"thin", in, "-o", single, "--min-support", "64", "--quiet"}) == 0);
    REQUIRE(run_cli({"plan", in, "--parts", "4", "-o", plan, "--min-support", "64", "--quiet"}) == 0);
    REQUIRE(run_parts(plan, 4) == 0);
    const std::string part2 = read_bytes(plan + "/part-0002.xyz64");
    REQUIRE(run_cli({"thin", "--plan", plan, "--part", "2", "--threads", "1", "--quiet"}) == 0);
    CHECK(read_bytes(plan + "/part-0002.xyz64") == part2);
    REQUIRE(run_cli({"merge", plan, "-o", merged, "--quiet"}) == 0);
    CHECK(read_bytes(single) == read_bytes(merged));
  }
  // PLY in, LAS out: the merge makes the fresh LAS layout thin makes.
  REQUIRE(run_cli({"thin", dir + "/scan.ply", "-o", dir + "/single-ply.las", "--min-support", "64",
                   "--quiet"}) == 0);
  REQUIRE(run_cli({"merge", dir + "/plan-ply", "-o", dir + "/merged-ply.las", "--quiet"}) == 0);
  CHECK(read_bytes(dir + "/single-ply.las") == read_bytes(dir + "/merged-ply.las"));
}

TEST_CASE(
    "merge refuses missing parts, parts of another plan and a changed input, and thin --plan checks its "
    "part") {
  const auto dir = temp_dir("cli_plan_bad");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", a = dir + "/a", b = dir + "/b", out = dir + "/out.ply";
  REQUIRE(run_cli({"plan", in, "--parts", "3", "-o", a, "--quiet"}) == 0);
  REQUIRE(run_cli({"plan", in, "--parts", "3", "-o", b, "--quiet"}) == 0);
  CHECK(run_cli({"thin", "--plan", a, "--part", "3", "--quiet"}) == 3);       // no such part
  CHECK(run_cli({"thin", "--plan", a, "--part", "0", "--scale", "1"}) == 2);  // the plan fixes it
  CHECK(run_cli({"thin", "--plan", a, "--part", "0", in, "-o", out}) == 2);   // no INPUT, no -o
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  CHECK(run_cli({"thin", "--plan", a, "--quiet"}) == 2);  // no part given
  ::setenv("SLURM_ARRAY_TASK_ID", "1", 1);
  CHECK(run_cli({"thin", "--plan", a, "--quiet"}) == 0);  // the array task's part
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  CHECK(exists(a + "/part-0001.json"));
  CHECK(run_cli({"merge", a, "-o", out, "--quiet"}) == 3);  // parts 0 and 2 missing
  CHECK_FALSE(exists(out));
  REQUIRE(run_cli({"thin", "--plan", a, "--part", "0", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", "--plan", b, "--part", "2", "--quiet"}) == 0);
  std::filesystem::copy_file(b + "/part-0002.json", a + "/part-0002.json");
  std::filesystem::copy_file(b + "/part-0002.xyz64", a + "/part-0002.xyz64");
  CHECK(run_cli({"merge", a, "-o", out, "--quiet"}) == 3);  // part 2 is b's
  CHECK_FALSE(exists(out));
  REQUIRE(run_cli({"thin", "--plan", a, "--part", "2", "--quiet"}) == 0);  // rerun: replaced
  REQUIRE(run_cli({"merge", a, "-o", out, "--quiet"}) == 0);
  write_bytes(in, read_bytes(in) + "x");  // the input changed after planning
  CHECK(run_cli({"merge", a, "-o", dir + "/late.ply", "--quiet"}) == 3);
  CHECK_FALSE(exists(dir + "/late.ply"));
}

TEST_CASE("plan --queries, project --plan, merge: the bytes of one project, for PointLSP and DP") {
  const auto dir = temp_dir("cli_plan_project");
  write_scans(dir);
  Cloud q = noisy_wave(10000, 0.1, 0.02, 8);
  q.push_point(4.0, 4.0, 4.0);  // far from the cloud
  io::write_cloud(dir + "/queries.ply", q, io::Layout{});
  const std::string cloud = dir + "/scan.ply", queries = dir + "/queries.ply";
  for (const std::string direction : {"", "0.2,0,1"}) {
    CAPTURE(direction);
    const std::string single = dir + "/single.ply", plan = dir + "/plan", merged_ply = dir + "/merged.ply";
    std::vector<std::string> one = {"project", "--cloud", cloud,           "--queries", queries,
                                    "-o",      single,    "--min-support", "64",        "--quiet"};
    std::vector<std::string> planned = {"plan", cloud, "--queries",     queries, "--parts", "4",
                                        "-o",   plan,  "--min-support", "64",    "--quiet"};
    if (!direction.empty()) {
      one.insert(one.end(), {"--direction", direction});
      planned.insert(planned.end(), {"--direction", direction});
    }
    REQUIRE(run_cli(one) == 0);
    REQUIRE(run_cli(planned) == 0);
    CHECK(run_cli({"thin", "--plan", plan, "--part", "0", "--quiet"}) == 2);  // a projection plan
    CHECK(run_cli({"project", "--plan", plan, "--part", "0", "--queries", queries, "--quiet"}) == 2);
    CHECK(run_cli({"merge", plan, "-o", merged_ply, "--quiet"}) == 3);  // no part has run
    REQUIRE(run_parts(plan, 4, "project") == 0);
    const std::string part1 = read_bytes(plan + "/part-0001.proj");
    REQUIRE(run_cli({"project", "--plan", plan, "--part", "1", "--threads", "1", "--quiet"}) == 0);
    CHECK(read_bytes(plan + "/part-0001.proj") == part1);
    REQUIRE(run_cli({"merge", plan, "-o", merged_ply, "--quiet"}) == 0);
    CHECK(read_bytes(single) == read_bytes(merged_ply));
  }
  CHECK(run_cli({"project", "--plan", dir + "/plan-thin-none", "--part", "0", "--quiet"}) == 3);  // no plan
  REQUIRE(run_cli({"plan", cloud, "--parts", "2", "-o", dir + "/thin-plan", "--quiet"}) == 0);
  CHECK(run_cli({"project", "--plan", dir + "/thin-plan", "--part", "0", "--quiet"}) ==
        2);  // a thinning plan
  CHECK(run_cli({"plan", cloud, "--parts", "2", "-o", dir + "/p", "--direction", "0,0,1", "--quiet"}) == 2);
}

TEST_CASE("plan, parts, merge of one E57 scan: the bytes of one thin of that scan") {
  const auto dir = temp_dir("cli_plan_e57");
  // Two scans of one compressed vector: the wave, and the same points posed 10 units along x.
  io::write_cloud(dir + "/one.e57", noisy_wave(20000, 0.1, 0.003, 11), io::Layout{});
  auto [head, xml] = test::e57_head_and_xml(read_bytes(dir + "/one.e57"));
  const std::size_t begin = xml.find("<vectorChild"), end = xml.find("</vectorChild>") + 14;
  REQUIRE(begin != std::string::npos);
  std::string posed = xml.substr(begin, end - begin);
  const std::size_t t = posed.find("<translation type=\"Structure\"><x type=\"Float\">0</x>");
  REQUIRE(t != std::string::npos);
  posed.replace(t, 51, "<translation type=\"Structure\"><x type=\"Float\">10</x>");
  xml.insert(end, posed);
  write_bytes(dir + "/two.e57", test::e57_with_xml(head, xml));
  REQUIRE(io::read_cloud(dir + "/two.e57").cloud.size() == 40000);
  const auto scan1 = io::read_cloud(dir + "/two.e57", 1 << 16, {1}).cloud;
  REQUIRE(scan1.size() == 20000);
  CHECK(scan1.x[0] == io::read_cloud(dir + "/one.e57").cloud.x[0] + 10);

  const std::string single = dir + "/single.e57", merged = dir + "/merged.e57", plan = dir + "/plan";
  REQUIRE(run_cli({"thin", dir + "/two.e57", "--scan", "1", "-o", single, "--quiet"}) == 0);
  REQUIRE(run_cli({"plan", dir + "/two.e57", "--scan", "1", "--parts", "3", "-o", plan, "--quiet"}) == 0);
  REQUIRE(run_parts(plan, 3) == 0);
  REQUIRE(run_cli({"merge", plan, "-o", merged, "--quiet"}) == 0);  // the plan says which scan
  CHECK(read_bytes(single) == read_bytes(merged));
  CHECK(io::read_cloud(merged).cloud.size() == 20000);
  CHECK(run_cli({"thin", dir + "/two.e57", "--scan", "2", "-o", dir + "/none.e57", "--quiet"}) == 2);
  CHECK_FALSE(exists(dir + "/none.e57"));
}
