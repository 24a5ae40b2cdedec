// One thinning job split across a Slurm job array, against the same job in one process: a generated
// scan planned into 1, 2, 4, 8, 16 ... parts, the parts run as array tasks, then merged. Records the
// one-process time, and per split the plan's, every part's, the array's and the merge's, and whether
// the merged output has the one process's bytes.
//
//   cluster LSPROJ DIR RECORD.json [--points 30000000] [--parts 1,2,4,8,16] [--cpus-per-task 2]
//
// Needs a running cluster (SLURM_CONF; scripts/slurm-local.sh start). With --cpus-per-task equal to
// the node's CPUs the tasks run one at a time, so each part's time is its own and their sum, against
// the one process's, is the cost of splitting. The scan is perf/scans.hpp's wave (binary PLY).
#include "args.hpp"
#include "record.hpp"
#include "scans.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

using namespace lsproj;

namespace {

void run(const std::string& cmd) {
  std::cerr << cmd << "\n";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
}

// Runs `cmd` under /usr/bin/time: its wall seconds and peak resident bytes.
std::pair<double, double> timed(const std::string& dir, const std::string& cmd) {
  const std::string time_file = dir + "/time.txt";
  run("/usr/bin/time -o " + time_file + " -f '%M %e' " + cmd);
  std::ifstream t(time_file);
  double kb = 0, wall = 0;
  t >> kb >> wall;
  return {wall, kb * 1024};
}

nlohmann::json read_json(const std::string& path) {
  return nlohmann::json::parse(std::ifstream(path));
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The array's batch script: part $SLURM_ARRAY_TASK_ID of the plan, its threads from
// SLURM_CPUS_PER_TASK (no --threads), its report beside the plan.
std::string write_part_script(const std::string& dir, const std::string& lsproj, std::size_t cpus) {
  const std::string path = dir + "/part.sbatch";
  std::ofstream(path) << "#!/bin/bash\n"
                      << "#SBATCH --cpus-per-task=" << cpus << "\n"
                      << "#SBATCH --output=" << dir << "/part-%a.out\n"
                      << "exec " << lsproj << " thin --plan " << dir << "/plan --part $SLURM_ARRAY_TASK_ID"
                      << " --quiet --report " << dir << "/part-$SLURM_ARRAY_TASK_ID.json\n";
  return path;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: cluster LSPROJ DIR RECORD.json [--points N] [--parts N,N,...] [--cpus-per-task C]\n";
    return 2;
  }
  if (!std::getenv("SLURM_CONF")) {
    std::cerr << "cluster: SLURM_CONF is not set (start one: scripts/slurm-local.sh start)\n";
    return 2;
  }
  const std::string lsproj = std::filesystem::absolute(argv[1]).string(),
                    dir = std::filesystem::absolute(argv[2]).string(), record = argv[3];
  std::size_t points = 30000000, cpus = 2;
  std::vector<std::size_t> splits = {1, 2, 4, 8, 16};
  for (int i = 4; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--points") points = std::stoull(argv[i + 1]);
    if (key == "--parts") splits = perf::counts_of(argv[i + 1]);
    if (key == "--cpus-per-task") cpus = std::stoull(argv[i + 1]);
  }
  std::filesystem::create_directories(dir);
  const std::string scan = dir + "/scan.ply", single = dir + "/single.ply", merged = dir + "/merged.ply";
  perf::write_wave_scan(scan, points);

  // Threads as a part gets them: the same count, from the same variable.
  const std::string threads = "env SLURM_CPUS_PER_TASK=" + std::to_string(cpus) + " ";
  const auto [single_s, single_rss] = timed(dir, threads + lsproj + " thin " + scan + " -o " + single +
                                                     " --quiet --report " + dir + "/single.json");
  nlohmann::ordered_json rows = nlohmann::json::array();
  const nlohmann::ordered_json one_process = {{"wall_s", single_s},
                                              {"peak_rss_bytes", single_rss},
                                              {"points_per_s", static_cast<double>(points) / single_s},
                                              {"seconds", read_json(dir + "/single.json")["seconds"]}};
  const auto write = [&] {
    nlohmann::ordered_json body = {
        {"points", points}, {"cpus_per_task", cpus}, {"one_process", one_process}, {"splits", rows}};
    perf::write_record(record, "cluster", argc, argv, body);
  };
  for (const std::size_t parts : splits) {
    const std::string plan = dir + "/plan";
    std::filesystem::remove_all(plan);
    const auto [plan_s, plan_rss] =
        timed(dir, threads + lsproj + " plan " + scan + " --parts " + std::to_string(parts) + " -o " + plan +
                       " --quiet --report " + dir + "/plan.json");
    const std::size_t planned = read_json(dir + "/plan.json")["parts"].size();
    const std::string script = write_part_script(dir, lsproj, cpus);
    const auto submitted = std::chrono::steady_clock::now();
    run("sbatch --quiet --wait --array=0-" + std::to_string(planned - 1) + " " + script);
    const double array_s = seconds_since(submitted);
    nlohmann::ordered_json part_rows = nlohmann::json::array();
    double sum = 0, most = 0, least = 1e300;
    for (std::size_t p = 0; p < planned; ++p) {
      const nlohmann::json r = read_json(dir + "/part-" + std::to_string(p) + ".json");
      const double s = r["seconds"]["total"].get<double>();
      sum += s;
      most = std::max(most, s);
      least = std::min(least, s);
      part_rows.push_back({{"part", p},
                           {"points", r["points"]},
                           {"seconds", s},
                           {"threads", r["threads"]},
                           {"threads_from", r["threads_from"]}});
    }
    const auto [merge_s, merge_rss] =
        timed(dir, lsproj + " merge " + plan + " -o " + merged + " --quiet --report " + dir + "/merge.json");
    const bool same = std::system(("cmp -s " + single + " " + merged).c_str()) == 0;
    rows.push_back({{"parts", planned},
                    {"plan_s", plan_s},
                    {"plan_peak_rss_bytes", plan_rss},
                    {"plan_seconds", read_json(dir + "/plan.json")["seconds"]},
                    {"part_s_sum", sum},
                    {"part_s_max", most},
                    {"part_s_min", least},
                    {"part_s_mean", sum / static_cast<double>(planned)},
                    {"parts_over_one_process", sum / single_s},
                    {"array_wall_s", array_s},
                    {"merge_s", merge_s},
                    {"merge_peak_rss_bytes", merge_rss},
                    {"same_bytes_as_one_process", same},
                    {"part_rows", part_rows},
                    {"commit", std::getenv("LSPROJ_COMMIT") ? std::getenv("LSPROJ_COMMIT") : "unknown"},
                    {"date", perf::now_utc()}});
    std::cerr << rows.back().dump() << "\n";
    write();  // after every split: a partial record survives
    std::filesystem::remove_all(plan);
    std::filesystem::remove(merged);
  }
  std::filesystem::remove(scan);
  std::filesystem::remove(single);
  return 0;
}
