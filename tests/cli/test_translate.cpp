// lsproj translate: format conversion streamed in two passes. LAS to LAS gives back PDAL's reference
// files (records, VLRs, EVLRs and the header but for the fields recomputed from the points); PLY to LAS names
// what the point format cannot hold; values survive a round trip through the text formats.
#include "io/format.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>

using namespace lsproj;
using lsproj::test::exists;
using lsproj::test::read_bytes;
using lsproj::test::read_json;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;

namespace {

const std::string kPdal = test::pdal_dir();

// A LAS file with the header fields a writer recomputes from the points zeroed: the bounds (bytes
// 179-226), and where LAS 1.4 holds point formats 6-10 the legacy counts (107-130), which the
// specification has zero there and some writers fill.
std::string recomputed_fields_zeroed(std::string las) {
  std::fill(las.begin() + 179, las.begin() + 227, '\0');
  if (las[25] == 4 && static_cast<unsigned char>(las[104]) >= 6)
    std::fill(las.begin() + 107, las.begin() + 131, '\0');
  return las;
}

}  // namespace

TEST_CASE("translate: LAS to LAS keeps PDAL's reference files: records, VLRs, EVLRs and header") {
  if (!test::available(exists(kPdal + "/simple.las"), "the PDAL corpus at " + kPdal)) return;
  const auto dir = temp_dir("cli_translate_las");
  std::vector<std::string> files = {kPdal + "/simple.las", kPdal + "/test1_4.las", kPdal + "/extrabytes.las",
                                    kPdal + "/1.2-with-color.las", kPdal + "/100-points.las"};
  for (const auto& entry : std::filesystem::directory_iterator(kPdal + "/permutations"))
    if (entry.path().extension() == ".las" &&
        entry.path().filename().string().find("bad") == std::string::npos)
      files.push_back(entry.path().string());
  REQUIRE(files.size() > 5);
  for (const std::string& in : files) {
    CAPTURE(in);
    const std::string out = dir + "/out.las";
    if (run_cli({"translate", in, "-o", out, "--chunk-size", "77", "--quiet"}) != 0) {
      CHECK(run_cli({"info", in}) != 0);  // only a file the readers refuse may fail
      continue;
    }
    CHECK(recomputed_fields_zeroed(read_bytes(out)) == recomputed_fields_zeroed(read_bytes(in)));
    if (in == kPdal + "/simple.las") CHECK(read_bytes(out) == read_bytes(in));  // its header is exact
  }
}

TEST_CASE("translate: PLY to LAS keeps the fields LAS holds and names the attributes it drops") {
  const auto dir = temp_dir("cli_translate_ply");
  Cloud c = noisy_wave(5000, 0.1, 0.003, 3);
  const std::size_t red = c.add_attribute("red", ScalarType::u16);
  const std::size_t intensity = c.add_attribute("intensity", ScalarType::u16);
  const std::size_t quality = c.add_attribute("quality", ScalarType::f32);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.attributes[red].set(i, static_cast<double>(i % 60000));
    c.attributes[intensity].set(i, static_cast<double>((7 * i) % 65536));
    c.attributes[quality].set(i, 0.5 * static_cast<double>(i));
  }
  const std::string ply = dir + "/scan.ply", las = dir + "/scan.las", report = dir + "/r.json";
  io::write_cloud(ply, c, io::Layout{});
  REQUIRE(run_cli({"translate", ply, "-o", las, "--quiet", "--report", report}) == 0);
  const auto r = read_json(report);
  CHECK(r["points"].get<std::size_t>() == 5000);
  CHECK(r["attributes_dropped"] == nlohmann::json::array({"quality"}));
  CHECK(r["attributes_kept"] == nlohmann::json::array({"red", "intensity"}));
  const auto back = io::read_cloud(las);
  REQUIRE(back.cloud.size() == 5000);
  for (std::size_t i = 0; i < c.size(); i += 499) {
    CHECK(back.cloud.find("red")->get(i) == c.attributes[red].get(i));
    CHECK(back.cloud.find("intensity")->get(i) == c.attributes[intensity].get(i));
    CHECK(std::abs(back.cloud.x[i] - c.x[i]) < 1e-6);
  }
}

TEST_CASE("translate: PLY to XYZ to CSV to PLY keeps every value, bad input is exit 3, no output") {
  const auto dir = temp_dir("cli_translate_text");
  Cloud c = noisy_wave(3000, 0.1, 0.003, 4);
  const std::size_t q = c.add_attribute("quality", ScalarType::f64);
  for (std::size_t i = 0; i < c.size(); ++i) c.attributes[q].set(i, 0.1 * static_cast<double>(i));
  io::write_cloud(dir + "/a.ply", c, io::Layout{});
  REQUIRE(run_cli({"translate", dir + "/a.ply", "-o", dir + "/b.xyz", "--quiet"}) == 0);
  REQUIRE(run_cli({"translate", dir + "/b.xyz", "-o", dir + "/c.csv", "--quiet"}) == 0);
  REQUIRE(run_cli({"translate", dir + "/c.csv", "-o", dir + "/d.ply", "--quiet"}) == 0);
  const auto d = io::read_cloud(dir + "/d.ply");
  REQUIRE(d.cloud.size() == c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    REQUIRE(d.cloud.x[i] == c.x[i]);
    REQUIRE(d.cloud.z[i] == c.z[i]);
    REQUIRE(d.cloud.find("quality")->get(i) == c.attributes[q].get(i));
  }
  lsproj::test::write_bytes(dir + "/bad.ply", read_bytes(dir + "/a.ply").substr(0, 500));  // truncated
  CHECK(run_cli({"translate", dir + "/bad.ply", "-o", dir + "/out.las", "--quiet"}) == 3);
  CHECK_FALSE(exists(dir + "/out.las"));
  CHECK(run_cli({"translate", dir + "/missing.ply", "-o", dir + "/out.las", "--quiet"}) == 3);
}
