// thin out of core (a memory budget below the in-memory job's estimate) against thin in memory:
// the same output bytes in every format, with attributes, for any thread count; nothing left in
// the temporary directory; a budget too small even out of core is refused, naming one that works.
#include "engine/memory.hpp"
#include "io/format.hpp"
#include "io/las.hpp"
#include "io/ply.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin_out_of_core.hpp"
#include "support.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <cstdlib>
#include <filesystem>

using namespace lsproj;
using lsproj::test::exists;
using lsproj::test::list_dir;
using lsproj::test::read_bytes;
using lsproj::test::read_json;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;

namespace {

constexpr std::size_t kPoints = 30000;

// The scan with two attributes in PLY (binary and ascii), XYZ, CSV, and in LAS (format 3).
void write_scans(const std::string& dir) {
  Cloud c = noisy_wave(kPoints, 0.1, 0.003, 5);
  const std::size_t red = c.add_attribute("red", ScalarType::u8);
  const std::size_t quality = c.add_attribute("quality", ScalarType::f32);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.attributes[red].set(i, static_cast<double>(i % 256));
    c.attributes[quality].set(i, 0.25 * static_cast<double>(i));
  }
  io::write_cloud(dir + "/scan.ply", c, io::Layout{});
  io::write_cloud(dir + "/ascii.ply", c, io::Layout{io::ply_layout_for(c, io::PlyEncoding::ascii)});
  io::write_cloud(dir + "/scan.xyz", c, io::Layout{});
  io::write_cloud(dir + "/scan.csv", c, io::Layout{});
  Cloud l = noisy_wave(kPoints, 0.1, 0.003, 5);
  for (const auto& [name, type] : io::las_fields(3)) l.add_attribute(name, type);
  for (std::size_t i = 0; i < l.size(); ++i) l.find("intensity")->set(i, static_cast<double>(i % 65536));
  const double scale[3] = {1e-6, 1e-6, 1e-6}, offset[3] = {0.5, 0.5, 0.0};
  auto sink = io::open_las_sink(dir + "/scan.las", io::las_layout(2, 3, 0, scale, offset), l, l.size());
  io::write_chunks(*sink, l);
}

// Queries for project: near the surface, off it, far from it, and on cloud points.
void write_queries(const std::string& path, std::size_t n) {
  Cloud q = noisy_wave(n, 0.1, 0.02, 11);
  const Cloud on = noisy_wave(50, 0.1, 0.003, 5);  // points of the scan itself
  for (std::size_t i = 0; i < on.size(); ++i) q.push_point(on.x[i], on.y[i], on.z[i]);
  q.push_point(5.0, 5.0, 5.0);
  q.push_point(-3.0, 0.5, 0.2);
  q.push_point(0.5, 0.5, 40.0);
  io::write_cloud(path, q, io::Layout{});
}

// A budget that leaves room for `more` points beyond the smallest subtree (4096 points) on 2 threads.
std::string budget_for(std::size_t more) {
  return std::to_string(smallest_out_of_core_budget(kPoints, 2) + more * 192);
}

}  // namespace

TEST_CASE("thin out of core: the in-memory bytes in every format, many subtrees, nothing left behind") {
  const auto dir = temp_dir("cli_ooc"), temp = dir + "/tmp";
  std::filesystem::create_directories(temp);
  write_scans(dir);
  for (const std::string name : {"scan.ply", "ascii.ply", "scan.xyz", "scan.csv", "scan.las"}) {
    CAPTURE(name);
    const std::string in = dir + "/" + name, mem = dir + "/mem-" + name, ooc = dir + "/ooc-" + name,
                      report = dir + "/r.json";
    REQUIRE(run_cli({"thin", in, "-o", mem, "--threads", "2", "--quiet"}) == 0);
    REQUIRE(run_cli({"thin", in, "-o", ooc, "--threads", "2", "--memory", budget_for(0), "--temp", temp,
                     "--chunk-size", "5000", "--quiet", "--report", report}) == 0);
    const auto r = read_json(report);
    REQUIRE(r.contains("out_of_core"));
    CHECK(r["out_of_core"]["subtrees"].get<std::size_t>() >= 8);
    CHECK(r["out_of_core"]["temp_bytes_written"].get<std::size_t>() > kPoints * 32);
    CHECK(read_bytes(mem) == read_bytes(ooc));
    CHECK(read_bytes(mem) != read_bytes(in));
    CHECK(list_dir(temp).empty());
  }
}

TEST_CASE("thin out of core: the same bytes for 1 and 2 threads, any budget and chunk size") {
  const auto dir = temp_dir("cli_ooc_det");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", a = dir + "/a.ply", b = dir + "/b.ply", c = dir + "/c.ply";
  REQUIRE(run_cli({"thin", in, "-o", a, "--threads", "1", "--memory", budget_for(2000), "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", in, "-o", b, "--threads", "2", "--memory", budget_for(16000), "--chunk-size",
                   "333", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", in, "-o", c, "--threads", "2", "--quiet"}) == 0);
  CHECK(read_bytes(a) == read_bytes(b));
  CHECK(read_bytes(a) == read_bytes(c));
  CHECK(list_dir(dir).size() == 8);  // the five inputs and the three outputs: no temporaries beside them
  // Into another format: a fresh LAS layout from the same bounds.
  REQUIRE(run_cli({"thin", in, "-o", dir + "/m.las", "--threads", "2", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", in, "-o", dir + "/o.las", "--threads", "2", "--memory", budget_for(0),
                   "--quiet"}) == 0);
  CHECK(read_bytes(dir + "/m.las") == read_bytes(dir + "/o.las"));
}

TEST_CASE("thin out of core: a budget too small even out of core is refused, and the one it names works") {
  const auto dir = temp_dir("cli_ooc_small");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", out = dir + "/out.ply";
  const std::size_t smallest = smallest_out_of_core_budget(kPoints, 2);
  CHECK(run_cli({"thin", in, "-o", out, "--threads", "2", "--memory", std::to_string(smallest - 1),
                 "--quiet"}) == 2);
  CHECK_FALSE(exists(out));
  CHECK(run_cli({"thin", in, "-o", out, "--threads", "2", "--memory",
                 std::to_string(smallest / (1 << 20) + 1) + "M", "--quiet"}) == 0);
  // The in-memory job's reader must not have been given up before the budget was crossed.
  CHECK(run_cli({"thin", in, "-o", out, "--threads", "2", "--memory", "1K", "--quiet"}) == 2);
}

TEST_CASE("thin out of core: a temporary directory that does not exist is exit 4 and leaves nothing") {
  const auto dir = temp_dir("cli_ooc_temp");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", out = dir + "/out.ply";
  CHECK(run_cli({"thin", in, "-o", out, "--threads", "2", "--memory", budget_for(0), "--temp",
                 dir + "/missing", "--quiet"}) == 4);
  CHECK_FALSE(exists(out));
}

TEST_CASE("thin out of core: 200,000 points in 32 or more subtrees, the in-memory bytes") {
  const auto dir = temp_dir("cli_ooc_large");
  constexpr std::size_t n = 200000;
  io::write_cloud(dir + "/scan.ply", noisy_wave(n, 0.1, 0.0005, 9), io::Layout{});
  const std::string in = dir + "/scan.ply", mem = dir + "/mem.ply", ooc = dir + "/ooc.ply",
                    report = dir + "/r.json";
  REQUIRE(run_cli({"thin", in, "-o", mem, "--threads", "2", "--quiet"}) == 0);
  const std::string budget = std::to_string(smallest_out_of_core_budget(n, 2) + 2000 * 192);
  REQUIRE(run_cli({"thin", in, "-o", ooc, "--threads", "2", "--memory", budget, "--quiet", "--report",
                   report}) == 0);
  const auto r = read_json(report);
  CHECK(r["out_of_core"]["subtrees"].get<std::size_t>() >= 32);
  CHECK(r["out_of_core"]["streamed_levels"].get<std::size_t>() >= 5);
  CHECK(read_bytes(mem) == read_bytes(ooc));
}

TEST_CASE(
    "project out of core: the in-memory bytes for PointLSP and DP, 1 and 2 threads, far reads counted") {
  const auto dir = temp_dir("cli_ooc_project"), temp = dir + "/tmp";
  std::filesystem::create_directories(temp);
  write_scans(dir);
  write_queries(dir + "/queries.ply", 12000);
  const std::string cloud = dir + "/scan.ply", queries = dir + "/queries.ply", report = dir + "/r.json";
  for (const std::string direction : {"", "0.2,0,1"}) {
    for (const std::string ext : {"ply", "xyz"}) {
      CAPTURE(direction);
      CAPTURE(ext);
      const std::string mem = dir + "/mem." + ext, ooc = dir + "/ooc." + ext;
      std::vector<std::string> args = {"project", "--cloud", cloud, "--queries", queries, "--quiet"};
      if (!direction.empty()) args.insert(args.end(), {"--direction", direction});
      auto in_memory = args, out_of_core = args;
      in_memory.insert(in_memory.end(), {"-o", mem, "--threads", "2"});
      out_of_core.insert(out_of_core.end(),
                         {"-o", ooc, "--threads", ext == "ply" ? "2" : "1", "--memory", budget_for(0),
                          "--temp", temp, "--chunk-size", "4000", "--report", report});
      REQUIRE(run_cli(in_memory) == 0);
      REQUIRE(run_cli(out_of_core) == 0);
      const auto r = read_json(report);
      REQUIRE(r.contains("out_of_core"));
      CHECK(r["out_of_core"]["subtrees"].get<std::size_t>() >= 2);
      CHECK(r["out_of_core"]["far_pages_read"].get<std::size_t>() > 0);
      CHECK(r["projection"]["queries"].get<std::size_t>() == 12053);
      CHECK(read_bytes(mem) == read_bytes(ooc));
      CHECK(list_dir(temp).empty());
    }
  }
  // Only the queries over the budget: the cloud is spilled with them, the same bytes.
  const std::string mem = dir + "/mem.ply", ooc = dir + "/ooc-queries.ply";
  write_queries(dir + "/many.ply", 60000);
  REQUIRE(run_cli({"project", "--cloud", cloud, "--queries", dir + "/many.ply", "-o", mem, "--quiet"}) == 0);
  const std::size_t cloud_alone = estimated_job_bytes(kPoints, 5);
  REQUIRE(run_cli({"project", "--cloud", cloud, "--queries", dir + "/many.ply", "-o", ooc, "--quiet",
                   "--memory", std::to_string(cloud_alone + 1000), "--temp", temp, "--report", report}) == 0);
  CHECK(read_json(report).contains("out_of_core"));
  CHECK(read_bytes(mem) == read_bytes(ooc));
}

namespace {

// lsproj thin scan.ply out of core with its temporaries in `temp`, run by the shell after `prefix`:
// its exit status, its stderr in err.txt.
int thin_within(const std::string& dir, const std::string& prefix, const std::string& temp) {
  const std::string lsproj = test::lsproj_binary();
  const std::string cmd = prefix + lsproj + " thin " + dir + "/scan.ply -o " + dir +
                          "/out.ply --threads 2 --memory " + budget_for(0) + " --temp " + temp +
                          " --quiet 2>" + dir + "/err.txt";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

TEST_CASE("out of core: temporary space running out is exit 4 with a message, and nothing is left") {
  const auto dir = temp_dir("cli_ooc_full");
  write_scans(dir);
  // A file-size limit (32 MiB) below the temporaries' first reservation: every write past it fails
  // (EFBIG) as on a full disk, in any environment.
  const std::string temp = dir + "/tmp";
  std::filesystem::create_directories(temp);
  CHECK(thin_within(dir, "ulimit -f 65536; exec ", temp) == 4);
  CHECK(read_bytes(dir + "/err.txt").find("temporary space") != std::string::npos);
  CHECK_FALSE(exists(dir + "/out.ply"));
  CHECK(list_dir(temp).empty());
}

TEST_CASE("out of core: a full file system (a 2 MiB tmpfs) is exit 4 with a message, and nothing is left") {
  const auto dir = temp_dir("cli_ooc_tmpfs");
  const std::string small = dir + "/small";
  std::filesystem::create_directories(small);
  const bool mounted =
      std::system(("mount -t tmpfs -o size=2m tmpfs " + small + " 2>/dev/null").c_str()) == 0;
  if (!test::available(mounted, "a tmpfs this process may mount (root, or CAP_SYS_ADMIN)")) return;
  write_scans(dir);
  CHECK(thin_within(dir, "exec ", small) == 4);
  CHECK(read_bytes(dir + "/err.txt").find("No space left") != std::string::npos);
  CHECK_FALSE(exists(dir + "/out.ply"));
  CHECK(list_dir(small).empty());
  CHECK(std::system(("umount " + small).c_str()) == 0);
}

TEST_CASE("thin out of core: SIGTERM or SIGKILL mid-run leaves no output and no temporary file") {
  const auto dir = temp_dir("cli_ooc_signal"), temp = dir + "/tmp";
  std::filesystem::create_directories(temp);
  constexpr std::size_t n = 200000;
  io::write_cloud(dir + "/scan.ply", noisy_wave(n, 0.1, 0.01, 4), io::Layout{});
  const std::string lsproj = test::lsproj_binary();
  const std::string budget = std::to_string(smallest_out_of_core_budget(n, 2) + 4000 * 192);
  for (const int sig : {SIGTERM, SIGKILL}) {
    CAPTURE(sig);
    // The signal comes when the job has reached its projecting stage, as its progress line says
    // (printed on a terminal: the job runs on a pseudo-terminal); no sleep, however fast the machine.
    const std::string in = dir + "/scan.ply", out = dir + "/out.ply";  // made before fork: none after
    int terminal = -1;
    const pid_t pid = ::forkpty(&terminal, nullptr, nullptr, nullptr);
    REQUIRE(pid >= 0);
    if (pid == 0) {
      ::execl(lsproj.c_str(), "lsproj", "thin", in.c_str(), "-o", out.c_str(), "--threads", "2", "--memory",
              budget.c_str(), "--temp", temp.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    std::string said;
    char buf[256];
    for (ssize_t got;
         said.find("projecting") == std::string::npos && (got = ::read(terminal, buf, sizeof buf)) > 0;)
      said.append(buf, static_cast<std::size_t>(got));
    INFO(said);
    CHECK(said.find("projecting") != std::string::npos);
    REQUIRE(::kill(pid, sig) == 0);
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    ::close(terminal);
    CHECK(WIFSIGNALED(status));  // it was still running, and the signal ended it
    CHECK(list_dir(temp).empty());
    CHECK(list_dir(dir).size() == 2);  // scan.ply and tmp/ only
  }
}
