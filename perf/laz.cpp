// LAZ against LAS on a whole file: an airborne-like scan of N points (default 10^7) in scan order,
// written as LAS and LAZ (point format 3 of LAS 1.2, pointwise chunks, and 7 of LAS 1.4, layered
// chunks), then read back on 1 and 2 threads, with laz-perf (npm, WASM) decoding the same LAZ in the
// same run; its records must equal lsproj's. Throughput is points/s and MB/s of the uncompressed
// records; the ratio is LAS bytes over LAZ bytes.
//
// Usage: laz OUT_DIR RECORD.json [--points N] [--laz-perf NODE_MODULES] [--decoder DECODE.cjs] [--keep]
#include "args.hpp"
#include "io/format.hpp"
#include "io/las.hpp"
#include "record.hpp"

#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>
#include <variant>

using namespace lsproj;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Scan lines across a rolling terrain: x along the line, lines stepping in y, returns of 1 or 2,
// ground and vegetation classes, GPS time rising steadily, colour and intensity varying smoothly.
Cloud scan(std::uint8_t format, std::size_t n) {
  Cloud c;
  for (const auto& [name, type] : io::las_fields(format)) c.add_attribute(name, type);
  c.resize(n);
  std::mt19937 rng(42);
  std::normal_distribution<double> jitter(0.0, 0.02);
  const std::size_t per_line = 2000;
  const auto column = [&](const char* name) { return c.find(name); };
  for (std::size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(i % per_line) * 0.5, v = static_cast<double>(i / per_line) * 0.5;
    const bool second = rng() % 10 == 0;
    c.x[i] = 1000.0 + u + jitter(rng);
    c.y[i] = 2000.0 + v + jitter(rng);
    c.z[i] = 100.0 + 5.0 * std::sin(u * 0.01) * std::cos(v * 0.013) +
             (second ? 3.0 + jitter(rng) * 50 : jitter(rng));
    const double smooth = 0.5 + 0.5 * std::sin(u * 0.02 + v * 0.03);
    column("intensity")->set(i, std::floor(200 + 600 * smooth + rng() % 40));
    column("return_number")->set(i, second ? 2 : 1);
    column("number_of_returns")->set(i, second ? 2 : 1);
    column("classification")->set(i, second ? 5 : 2);
    column("point_source_id")->set(i, static_cast<double>(1 + i / (per_line * 200)));
    column("gps_time")->set(i, 3.0e5 + 1.0e-5 * static_cast<double>(i));
    column(format >= 6 ? "scan_angle" : "scan_angle_rank")
        ->set(i,
              std::round((static_cast<double>(i % per_line) / per_line - 0.5) * (format >= 6 ? 3000 : 40)));
    column("red")->set(i, std::floor(20000 + 30000 * smooth) + rng() % 256);
    column("green")->set(i, std::floor(15000 + 20000 * smooth) + rng() % 256);
    column("blue")->set(i, std::floor(10000 + 10000 * smooth) + rng() % 256);
  }
  return c;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The point records of a LAS file: after its header and VLRs, as many as its header counts.
std::string records_of(const std::string& las) {
  const auto source = io::open_source(las);
  const auto& layout = std::get<io::LasLayout>(source->layout());
  return file_bytes(las).substr(layout.head.size(),
                                static_cast<std::size_t>(io::las_point_count(layout)) * layout.record_length);
}

// The file streamed through its reader chunk by chunk (as lsproj's streaming passes read), the
// records decoded into the chunk's columns.
double read_seconds(const std::string& path, int threads, std::size_t expect) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  const auto t0 = Clock::now();
  auto source = io::open_source(path);
  Cloud chunk = source->schema();
  std::size_t points = 0;
  while (const std::size_t got = source->read(chunk, 1 << 20)) points += got;
  const double s = seconds_since(t0);
  if (points != expect) throw std::runtime_error("read " + std::to_string(points) + " points");
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: laz OUT_DIR RECORD.json [--points N] [--laz-perf NODE_MODULES] [--decoder FILE]\n");
    return 2;
  }
  const std::string dir = argv[1], record = argv[2];
  std::size_t n = 10000000;
  std::string modules = "build/decoders/node_modules", decoder = "tests/decoders/laz-perf.cjs";
  bool keep = false;
  for (int i = 3; i < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--keep") {  // the files stay in OUT_DIR
      keep = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) throw std::invalid_argument(key + " expects a value");
    if (key == "--points")
      n = perf::counts_of(argv[i + 1]).at(0);
    else if (key == "--laz-perf")
      modules = argv[i + 1];
    else if (key == "--decoder")
      decoder = argv[i + 1];
    else
      throw std::invalid_argument("unknown option " + key);
  }
  const bool laz_perf = std::filesystem::exists(modules + "/laz-perf/package.json");
  std::filesystem::create_directories(dir);
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("%-8s %10s %10s %7s %9s %9s %9s %9s %9s %9s\n", "format", "LAS MB", "LAZ MB", "ratio",
              "write LAS", "write LAZ", "read LAS", "LAZ 1t", "LAZ 2t", "laz-perf");
  for (const std::uint8_t format : {std::uint8_t{3}, std::uint8_t{7}}) {
    const Cloud cloud = scan(format, n);
    const double scale[3] = {0.001, 0.001, 0.001}, offset[3] = {1000, 2000, 0};
    const io::LasLayout las_layout = io::las_layout(format >= 6 ? 4 : 2, format, 0, scale, offset);
    const io::Layout layout{las_layout};
    const std::string las = dir + "/scan" + std::to_string(format) + ".las",
                      laz = las.substr(0, las.size() - 1) + "z";
    auto t0 = Clock::now();
    io::write_cloud(las, cloud, layout);
    const double write_las = seconds_since(t0);
    t0 = Clock::now();
    io::write_cloud(laz, cloud, layout);
    const double write_laz = seconds_since(t0);
    const double las_bytes = static_cast<double>(std::filesystem::file_size(las)),
                 laz_bytes = static_cast<double>(std::filesystem::file_size(laz));
    const double read_las = read_seconds(las, 2, n), read_laz_1 = read_seconds(laz, 1, n),
                 read_laz_2 = read_seconds(laz, 2, n);
    nlohmann::ordered_json laz_perf_row = nullptr;
    double laz_perf_s = 0;
    if (laz_perf) {
      const std::string out = laz + ".laz-perf";
      const std::string cmd =
          "NODE_PATH=" + modules + " node " + decoder + " " + laz + " " + out + " > /dev/null";
      t0 = Clock::now();
      if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
      laz_perf_s = seconds_since(t0);
      const bool same = file_bytes(out) == records_of(las);
      laz_perf_row = {{"seconds", laz_perf_s},
                      {"points_per_s", static_cast<double>(n) / laz_perf_s},
                      {"same_records", same}};
      std::filesystem::remove(out);
      if (!same) std::fprintf(stderr, "laz-perf's records differ from lsproj's (format %d)\n", format);
    }
    const double record_mb = static_cast<double>(n) * las_layout.record_length / 1e6;
    const auto rate = [&](double s) {
      return nlohmann::ordered_json{
          {"seconds", s}, {"points_per_s", static_cast<double>(n) / s}, {"mb_per_s", record_mb / s}};
    };
    rows.push_back({{"point_format", format},
                    {"points", n},
                    {"las_bytes", las_bytes},
                    {"laz_bytes", laz_bytes},
                    {"ratio", las_bytes / laz_bytes},
                    {"write_las", rate(write_las)},
                    {"write_laz", rate(write_laz)},
                    {"read_las_2_threads", rate(read_las)},
                    {"read_laz_1_thread", rate(read_laz_1)},
                    {"read_laz_2_threads", rate(read_laz_2)},
                    {"laz_perf_decode", laz_perf_row}});
    std::printf("%-8d %10.1f %10.1f %7.2f %8.2fs %8.2fs %8.2fs %8.2fs %8.2fs %8.2fs\n", format,
                las_bytes / 1e6, laz_bytes / 1e6, las_bytes / laz_bytes, write_las, write_laz, read_las,
                read_laz_1, read_laz_2, laz_perf_s);
    if (!keep) {
      std::filesystem::remove(las);
      std::filesystem::remove(laz);
    }
  }
  perf::write_record(record, "laz", argc, argv, rows);
  std::printf("written: %s\n", record.c_str());
}
