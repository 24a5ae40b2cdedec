// LAZ reading against PDAL's reference files: every .laz written by LASzip and libLAS (LAS 1.2
// point format 3, one with padding before the points) decodes to exactly the records of the .las
// it came from, and thin reads it as it reads the .las; malformed LAZ is InputError, never a crash;
// writing .laz, the version 1 items of old LASzip and the layered LAZ of point formats 6-10 are
// refused with a message.
#include "io/format.hpp"
#include "support.hpp"

#include <lsproj/errors.hpp>

#include <doctest/doctest.h>

#include <cstring>

using namespace lsproj;
using namespace lsproj::io;
using lsproj::test::read_bytes;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;
using lsproj::test::write_bytes;

namespace {

const std::string kPdal = test::pdal_dir();

// The point records of a LAS file (from its header's offset, count and record length).
std::string records_of(const std::string& las) {
  std::uint32_t offset, count;
  std::uint16_t length;
  std::memcpy(&offset, las.data() + 96, 4);
  std::memcpy(&length, las.data() + 105, 2);
  std::memcpy(&count, las.data() + 107, 4);
  return las.substr(offset, std::size_t{count} * length);
}

bool corpus_here() {
  if (test::exists(kPdal + "/simple.laz")) return true;
  MESSAGE("SKIPPED: PDAL corpus not found at " << kPdal);
  return false;
}

}  // namespace

TEST_CASE("LAZ: LASzip's and libLAS's files decode to exactly the records of the LAS they came from") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_reference");
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"simple.laz", "simple.las"},
      {"laszip-generated.laz", "basefile.las"},
      {"liblas-generated.laz", "basefile.las"},
      {"laszip-generated_with2bytespadding.laz", "basefile.las"}};
  for (const auto& [laz, las] : pairs) {
    CAPTURE(laz);
    const auto a = read_cloud(kPdal + "/" + laz, 100), b = read_cloud(kPdal + "/" + las);
    REQUIRE(a.cloud.size() == b.cloud.size());
    REQUIRE(a.cloud.attributes.size() == b.cloud.attributes.size());
    for (std::size_t i = 0; i < a.cloud.size(); ++i) {
      REQUIRE(a.cloud.point(i) == b.cloud.point(i));
      for (std::size_t k = 0; k < a.cloud.attributes.size(); ++k)
        REQUIRE(a.cloud.attributes[k].get(i) == b.cloud.attributes[k].get(i));
    }
    // Written as LAS: the same record bytes, the LASzip VLR gone.
    write_cloud(dir + "/out.las", a.cloud, a.layout);
    const std::string out = read_bytes(dir + "/out.las");
    CHECK(records_of(out) == records_of(read_bytes(kPdal + "/" + las)));
    CHECK(out.find("laszip encoded") == std::string::npos);
    CHECK(static_cast<unsigned char>(out[104]) == 3);
  }
}

TEST_CASE("LAZ: thin in.laz writes the records thin in.las writes") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_thin");
  REQUIRE(run_cli({"thin", kPdal + "/simple.laz", "-o", dir + "/a.las", "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", kPdal + "/simple.las", "-o", dir + "/b.las", "--quiet"}) == 0);
  CHECK(records_of(read_bytes(dir + "/a.las")) == records_of(read_bytes(dir + "/b.las")));
  CHECK(run_cli({"thin", kPdal + "/simple.las", "-o", dir + "/c.laz", "--quiet"}) == 4);  // not written yet
  CHECK_FALSE(test::exists(dir + "/c.laz"));
  CHECK(run_cli({"info", kPdal + "/1.2-with-color.copc.laz"}) == 3);                     // layered: not yet
  CHECK(run_cli({"info", kPdal + "/simple-laszip-compressor-version-1.2r0.laz"}) == 3);  // version 1 items
}

TEST_CASE("LAZ: truncated, cut and corrupted files are InputError, never a crash") {
  if (!corpus_here()) return;
  const auto dir = temp_dir("laz_bad");
  const std::string good = read_bytes(kPdal + "/simple.laz");
  const std::string path = dir + "/bad.laz";
  std::size_t refused = 0, read = 0;
  const auto attempt = [&](const std::string& bytes) {
    write_bytes(path, bytes);
    try {
      read_cloud(path);
      ++read;
    } catch (const InputError&) {
      ++refused;
    }
  };
  for (std::size_t cut : {100, 400, 800, 1000, 5000, 12000, 18000})
    attempt(good.substr(0, std::min(cut, good.size() - 1)));
  for (std::size_t at = 600; at < good.size(); at += 997) {  // a byte flipped: garbage values at worst
    std::string b = good;
    b[at] = static_cast<char>(b[at] ^ 0x5A);
    attempt(b);
  }
  std::string lying = good;  // the chunk table said to lie past the end
  const std::uint32_t offset = [&] {
    std::uint32_t o;
    std::memcpy(&o, good.data() + 96, 4);
    return o;
  }();
  const std::int64_t far = 1 << 30;
  std::memcpy(lying.data() + offset, &far, 8);
  attempt(lying);
  CHECK(refused >= 8);  // every cut file and the lying offset
  CHECK(refused + read > 8);
}
