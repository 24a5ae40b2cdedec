// Whole thinning jobs on generated scans of 10^7 ... 2 x 10^8 points, in memory where the job fits
// and out of core under a memory budget: wall time, points per second, peak resident set
// (/usr/bin/time's maximum RSS), temporary bytes. Each run is `lsproj thin` as a user runs it, or
// with --project `lsproj project` of as many queries (another scan of the wave) onto the scan.
//
//   out_of_core LSPROJ DIR RECORD.json [--points 10000000,30000000] [--memory 4G] [--in-memory-max N]
//               [--project] [--carry]
//
// --carry keeps the rows of RECORD.json's earlier runs (each row names its commit and date) for the
// jobs, sizes and budgets this run does not measure, so that a long table can be measured in pieces.
//
// The scans (binary PLY, x y z doubles) are the wave of lsproj demo, noise 0.25 mean spacings along
// the normals, written a million points at a time; the scan and the outputs are removed after each N.
#include "args.hpp"
#include "io/format.hpp"
#include "record.hpp"
#include "scans.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

using namespace lsproj;

namespace {

struct Run {
  double wall_s = 0, peak_rss_bytes = 0;
  nlohmann::json report;
};

// `lsproj thin IN -o OUT`, or with queries `lsproj project --cloud IN --queries QUERIES -o OUT`.
Run run_job(const std::string& lsproj, const std::string& dir, const std::string& in,
            const std::string& queries, const std::string& out, const std::string& memory) {
  const std::string time_file = dir + "/time.txt", report = dir + "/report.json";
  const std::string job =
      queries.empty() ? " thin " + in : " project --cloud " + in + " --queries " + queries;
  std::string cmd = "/usr/bin/time -o " + time_file + " -f '%M %e' " + lsproj + job + " -o " + out +
                    " --quiet --report " + report + " --temp " + dir;
  if (!memory.empty()) cmd += " --memory " + memory;
  std::cerr << cmd << "\n";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
  Run r;
  std::ifstream t(time_file);
  double kb = 0;
  t >> kb >> r.wall_s;
  r.peak_rss_bytes = kb * 1024;
  r.report = nlohmann::json::parse(std::ifstream(report));
  return r;
}

bool same_bytes(const std::string& a, const std::string& b) {
  return std::system(("cmp -s " + a + " " + b).c_str()) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: out_of_core LSPROJ DIR RECORD.json [--points N,N,...] [--memory SIZE] "
                 "[--in-memory-max N]\n";
    return 2;
  }
  const std::string lsproj = argv[1], dir = argv[2], record = argv[3];
  std::vector<std::size_t> sizes = {10000000, 30000000};
  std::string memory = "4G";
  std::size_t in_memory_max = 30000000;
  bool carry = false, project = false;
  for (int i = 4; i < argc; ++i) {
    if (std::string(argv[i]) == "--carry") carry = true;
    if (std::string(argv[i]) == "--project") project = true;
  }
  for (int i = 4; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--carry" || key == "--project") {
      --i;
      continue;
    }
    if (key == "--points") sizes = perf::counts_of(argv[i + 1]);
    if (key == "--memory") memory = argv[i + 1];
    if (key == "--in-memory-max") in_memory_max = std::stoull(argv[i + 1]);
  }
  std::filesystem::create_directories(dir);
  nlohmann::ordered_json rows = nlohmann::json::array();
  nlohmann::ordered_json carried = nlohmann::json::array();
  const nlohmann::ordered_json earlier = carry && std::filesystem::exists(record)
                                             ? nlohmann::ordered_json::parse(std::ifstream(record))
                                             : nlohmann::ordered_json::object();
  if (earlier.contains("rows"))
    for (const auto& r : earlier["rows"]) {
      const bool measured_again =
          r.value("job", std::string("thin")) == (project ? "project" : "thin") &&
          std::find(sizes.begin(), sizes.end(), r["points"].get<std::size_t>()) != sizes.end() &&
          (r["mode"] == "in_memory" ? in_memory_max >= r["points"].get<std::size_t>()
                                    : r.value("budget", std::string()) == memory);
      if (!measured_again) carried.push_back(r);
    }
  const char* commit = std::getenv("LSPROJ_COMMIT");
  for (const std::size_t n : sizes) {
    const std::string scan = dir + "/scan.ply", mem = dir + "/job-mem.ply", ooc = dir + "/job-ooc.ply",
                      queries = project ? dir + "/queries.ply" : std::string();
    perf::write_wave_scan(scan, n);
    if (project) perf::write_wave_scan(queries, n, 1000001);  // seeds of their own
    const auto row = [&](const char* mode, const Run& r) {
      nlohmann::ordered_json j = {{"points", n},
                                  {"job", project ? "project" : "thin"},
                                  {"mode", mode},
                                  {"memory", r.report["memory"]},
                                  {"wall_s", r.wall_s},
                                  {"points_per_s", static_cast<double>(n) / r.wall_s},
                                  {"peak_rss_bytes", r.peak_rss_bytes},
                                  {"seconds", r.report["seconds"]},
                                  {"min_support", r.report["params"]["min_support"]},
                                  {"budget", mode == std::string("in_memory") ? std::string() : memory},
                                  {"commit", commit ? commit : "unknown"},
                                  {"date", perf::now_utc()}};
      if (r.report.contains("out_of_core")) j["out_of_core"] = r.report["out_of_core"];
      return j;
    };
    const Run o = run_job(lsproj, dir, scan, queries, ooc, memory);
    auto ooc_row = row("out_of_core", o);
    if (n <= in_memory_max) {
      const Run m = run_job(lsproj, dir, scan, queries, mem, "");
      ooc_row["same_bytes_as_in_memory"] = same_bytes(mem, ooc);
      rows.push_back(row("in_memory", m));
    }
    rows.push_back(ooc_row);
    std::cerr << rows.back().dump() << "\n";
    std::filesystem::remove(scan);
    if (project) std::filesystem::remove(queries);
    std::filesystem::remove(mem);
    std::filesystem::remove(ooc);
    nlohmann::ordered_json all = carried;
    for (const auto& r : rows) all.push_back(r);
    perf::write_record(record, "out_of_core", argc, argv,
                       all);  // after every size: a partial record survives
  }
  return 0;
}
