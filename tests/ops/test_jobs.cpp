// The file jobs of <lsproj/jobs.hpp> against the CLI that wraps them: the same bytes in memory and
// out of core, their options honoured, cancellation that leaves nothing behind.
#include <lsproj/lsproj.hpp>

#include "io/format.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin_out_of_core.hpp"
#include "support.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <set>
#include <string>

using namespace lsproj;
using lsproj::test::exists;
using lsproj::test::list_dir;
using lsproj::test::read_bytes;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;

namespace {

constexpr std::size_t kPoints = 20000;

std::string write_scan(const std::string& dir) {
  Cloud c = noisy_wave(kPoints, 0.1, 0.003, 5);
  const std::size_t red = c.add_attribute("red", ScalarType::u8);
  const std::size_t quality = c.add_attribute("quality", ScalarType::f32);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.attributes[red].set(i, static_cast<double>(i % 256));
    c.attributes[quality].set(i, 0.25 * static_cast<double>(i));
  }
  io::write_cloud(dir + "/scan.ply", c, io::Layout{});
  return dir + "/scan.ply";
}

// A budget the in-memory job does not fit, with room for a few subtrees out of core on 2 threads.
std::size_t out_of_core_budget() {
  return smallest_out_of_core_budget(kPoints, 2) + 2000 * 192;
}

}  // namespace

TEST_CASE("thin_file writes the CLI's bytes, in memory and out of core") {
  const auto dir = temp_dir("jobs_thin");
  const std::string in = write_scan(dir), cli = dir + "/cli.ply", mem = dir + "/mem.ply",
                    ooc = dir + "/ooc.ply";
  REQUIRE(run_cli({"thin", in, "-o", cli, "--threads", "2", "--quiet"}) == 0);
  JobOptions job;
  job.threads = 2;
  const JobReport a = thin_file(in, mem, {}, job);
  CHECK_FALSE(a.out_of_core);
  CHECK(a.points == kPoints);
  CHECK(a.stats.count() == kPoints);
  CHECK(a.params.h > 0);
  job.memory_budget = out_of_core_budget();
  job.chunk_points = 3000;
  std::set<std::string> stages;
  job.progress = [&](const std::string& stage, std::size_t done, std::size_t total) {
    stages.insert(stage);
    CHECK((total == 0 || done <= total));
  };
  const JobReport b = thin_file(in, ooc, {}, job);
  CHECK(b.out_of_core);
  CHECK(read_bytes(mem) == read_bytes(cli));
  CHECK(read_bytes(ooc) == read_bytes(cli));
  CHECK(stages == std::set<std::string>{"reading", "indexing (subtrees)", "projecting", "writing"});
  const auto r = nlohmann::json::parse(b.json);
  CHECK(r["command"] == "thin");
  CHECK(r["threads"] == 2);
  CHECK(r["threads_from"] == "threads");
  CHECK(r["memory"]["budget_bytes"] == job.memory_budget);
  CHECK(r["out_of_core"]["subtrees"].get<std::size_t>() >= 2);
  CHECK(r["params"]["h"].get<double>() == b.params.h);
}

TEST_CASE("project_file and normals_file write the CLI's bytes, the report file is the JSON returned") {
  const auto dir = temp_dir("jobs_project");
  const std::string in = write_scan(dir);
  REQUIRE(run_cli({"project", "--cloud", in, "--queries", in, "-o", dir + "/cli.csv", "--direction", "0,0,1",
                   "--quiet"}) == 0);
  JobOptions job;
  job.report = dir + "/r.json";
  const JobReport p = project_file(in, in, dir + "/lib.csv", {}, job, Vec3(0, 0, 1));
  CHECK(read_bytes(dir + "/lib.csv") == read_bytes(dir + "/cli.csv"));
  CHECK(nlohmann::json::parse(read_bytes(job.report)) == nlohmann::json::parse(p.json));
  job.memory_budget = out_of_core_budget();
  CHECK(project_file(in, in, dir + "/ooc.csv", {}, job, Vec3(0, 0, 1)).out_of_core);
  CHECK(read_bytes(dir + "/ooc.csv") == read_bytes(dir + "/cli.csv"));

  REQUIRE(run_cli({"normals", in, "-o", dir + "/n-cli.ply", "--quiet"}) == 0);
  normals_file(in, dir + "/n-lib.ply");
  CHECK(read_bytes(dir + "/n-lib.ply") == read_bytes(dir + "/n-cli.ply"));
  CHECK_THROWS_AS(normals_file(in, dir + "/n.las"), UsageError);
  CHECK_FALSE(exists(dir + "/n.las"));
}

TEST_CASE("a job whose cancel flag is set throws Cancelled and leaves no output, in memory and out of core") {
  const auto dir = temp_dir("jobs_cancel"), temp = dir + "/tmp";
  std::filesystem::create_directories(temp);
  const std::string in = write_scan(dir), out = dir + "/out.ply";
  for (const bool out_of_core : {false, true})
    for (const std::string at : {"reading", "projecting", "writing"}) {
      CAPTURE(out_of_core);
      CAPTURE(at);
      std::atomic<bool> cancel{false};
      JobOptions job;
      job.cancel = &cancel;
      job.temp_dir = temp;
      job.chunk_points = 1000;
      if (out_of_core) job.memory_budget = out_of_core_budget();
      job.progress = [&](const std::string& stage, std::size_t, std::size_t) {
        if (stage == at) cancel = true;
      };
      if (!out_of_core && at == "writing") continue;  // the in-memory writer reports no progress
      std::filesystem::remove(out);
      CHECK_THROWS_AS(thin_file(in, out, {}, job), Cancelled);
      CHECK_FALSE(exists(out));
      CHECK(list_dir(temp).empty());
      CHECK(list_dir(dir).size() == 2);  // scan.ply and tmp/
    }
}

TEST_CASE("translate_file names the attributes the target drops, bad parameters are UsageError") {
  const auto dir = temp_dir("jobs_translate");
  const std::string in = write_scan(dir);
  const auto r = nlohmann::json::parse(translate_file(in, dir + "/scan.xyz").json);
  CHECK(r["points"] == kPoints);
  CHECK(r["attributes_kept"] == nlohmann::json::array({"red", "quality"}));
  const auto las = nlohmann::json::parse(translate_file(in, dir + "/scan.las").json);
  CHECK(las["attributes_dropped"] == nlohmann::json::array({"quality"}));
  Params bad;
  bad.scale = -1.0;
  CHECK_THROWS_AS(thin_file(in, dir + "/x.ply", bad), UsageError);
  JobOptions job;
  job.threads = -2;
  CHECK_THROWS_AS(thin_file(in, dir + "/x.ply", {}, job), UsageError);
  CHECK_FALSE(exists(dir + "/x.ply"));
}
