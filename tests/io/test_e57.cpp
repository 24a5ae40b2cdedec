// E57 (io/e57.hpp) on files other software wrote (../shared/data/e57: PDAL's and libE57Format's):
// the values their README gives, scans merged with their poses, an empty scan, a page whose CRC
// does not match; hostile files made from them refused with InputError.
#include <lsproj/errors.hpp>
#include "io/e57.hpp"
#include "io/format.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

using namespace lsproj;

namespace {

std::string e57_dir() {
  const char* env = std::getenv("LSPROJ_E57_DIR");
  return env ? env : (std::filesystem::path(LSPROJ_SOURCE_DIR).parent_path() / "shared" / "data" / "e57").string();
}

std::uint32_t crc32c(const std::string& data) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (const unsigned char b : data) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ ((crc & 1) ? 0x82F63B78u : 0u);
  }
  return crc ^ 0xFFFFFFFFu;
}

// Every page's CRC recomputed after an edit, so that the edit, not the CRC, is what the reader meets.
std::string with_crcs(std::string bytes) {
  for (std::size_t page = 0; page + 1024 <= bytes.size(); page += 1024) {
    const std::uint32_t c = crc32c(bytes.substr(page, 1020));
    for (int k = 0; k < 4; ++k) bytes[page + 1020 + static_cast<std::size_t>(k)] = static_cast<char>(c >> (24 - 8 * k));
  }
  return bytes;
}

}  // namespace

TEST_CASE("e57: the reference files read with their documented values") {
  const std::string dir = e57_dir();
  if (!test::available(std::filesystem::exists(dir + "/A4.e57"), "the E57 reference files (../shared/data/e57)")) return;
  const auto a4 = io::read_cloud(dir + "/A4.e57").cloud;
  REQUIRE(a4.size() == 4);
  CHECK(std::abs(a4.x[0] - -44.300098) < 1e-6);
  CHECK(std::abs(a4.y[0] - -1.132100) < 1e-6);
  CHECK(std::abs(a4.z[0] - 0.335800) < 1e-6);
  REQUIRE(a4.find("green") != nullptr);
  CHECK(a4.find("green")->get(0) == 65535);
  CHECK(io::read_cloud(dir + "/B2.e57").cloud.size() == 2);
  // Two scans merge, B's points first.
  const auto ab = io::read_cloud(dir + "/A_B.e57").cloud;
  REQUIRE(ab.size() == 6);
  const auto b2 = io::read_cloud(dir + "/B2.e57").cloud;
  CHECK(ab.x[0] == b2.x[0]);
  CHECK(ab.x[2] == a4.x[0]);
  for (const char* c : {"red", "green", "blue", "intensity"}) CHECK(ab.find(c) != nullptr);
  const auto summary = io::describe_e57(dir + "/A_B.e57");
  REQUIRE(summary.scans.size() == 2);
  CHECK(summary.scans[0].points == 2);
  CHECK(summary.scans[1].points == 4);
  CHECK(summary.scans[0].fields.size() == 7);
  const auto cube = io::read_cloud(dir + "/ColouredCubeFloat.e57").cloud;
  CHECK(cube.size() == io::describe_e57(dir + "/ColouredCubeFloat.e57").scans.at(0).points);
  CHECK(cube.size() > 1000);
  CHECK(io::read_cloud(dir + "/ZeroPoints.e57").cloud.empty());
  // Chunks of 7 points read the same columns as one chunk.
  const auto small = io::read_cloud(dir + "/ColouredCubeFloat.e57", 7).cloud;
  CHECK(small.x == cube.x);
  CHECK(small.find("blue")->get(cube.size() - 1) == cube.find("blue")->get(cube.size() - 1));
}

TEST_CASE("e57: a bad CRC and hostile headers, sections and counts are InputError naming the file") {
  const std::string dir = e57_dir();
  if (!test::available(std::filesystem::exists(dir + "/A4.e57"), "the E57 reference files (../shared/data/e57)")) return;
  const auto refused = [](const std::string& path, const std::string& what) {
    try {
      io::read_cloud(path);
    } catch (const InputError& e) {
      const std::string m = e.what();
      CHECK(m.find(path) != std::string::npos);
      CHECK_MESSAGE(m.find(what) != std::string::npos, m);
      return;
    }
    FAIL("read without an error: " << path);
  };
  refused(dir + "/bad-crc.e57", "CRC-32C does not match");
  const std::string tmp = test::temp_dir("e57-hostile");
  const std::string a4 = test::read_bytes(dir + "/A4.e57");
  const auto write = [&](const std::string& name, const std::string& bytes) {
    test::write_bytes(tmp + "/" + name, bytes);
    return tmp + "/" + name;
  };
  refused(write("cut.e57", a4.substr(0, 2048 + 100)), "whole 1024-byte pages");
  std::string longer = a4;
  longer[16] = static_cast<char>(0x00);
  longer[17] = static_cast<char>(0x20);  // claims 8192 bytes
  refused(write("length.e57", with_crcs(longer)), "the header claims");
  std::string xml = a4;
  xml[24] = static_cast<char>(0xF0);
  xml[25] = static_cast<char>(0xFF);  // the XML section past the end
  refused(write("xml.e57", with_crcs(xml)), "XML section lies outside");
  // The XML's record count: 4 -> 9, more than the section's bits hold, and 4 -> 5, which they do
  // but its packets do not.
  const std::size_t at = a4.find("recordCount=\"4\"");
  REQUIRE(at != std::string::npos);
  std::string nine = a4, five = a4;
  nine[at + 13] = '9';
  five[at + 13] = '5';
  refused(write("nine.e57", with_crcs(nine)), "claims 9 records");
  refused(write("five.e57", with_crcs(five)), "ends after 4 of the 5 records");
  std::string offset = a4;
  const std::size_t fo = offset.find("fileOffset=\"48\"");
  REQUIRE(fo != std::string::npos);
  offset.replace(fo, 15, "fileOffset=\"99\"");  // not a section header there
  refused(write("offset.e57", with_crcs(offset)), "compressed vector");
  // A pose with NaN, written over the scan's description (the same length, inside one page).
  std::string pose = a4;
  const std::string description = "<description type=\"String\"><![CDATA[Created by CloudCompare v2.10-beta]]></description>";
  const std::size_t d = pose.find(description);
  REQUIRE(d != std::string::npos);
  REQUIRE(d / 1024 == (d + description.size()) / 1024);
  REQUIRE((d + description.size()) % 1024 < 1020);
  std::string nan_pose = "<pose type=\"Structure\"><rotation><w type=\"Float\">nan</w></rotation></pose>";
  REQUIRE(nan_pose.size() <= description.size());
  nan_pose.resize(description.size(), ' ');
  pose.replace(d, description.size(), nan_pose);
  refused(write("pose.e57", with_crcs(pose)), "pose is not finite");
  refused(write("signature.e57", with_crcs(std::string("ASTM-E58") + a4.substr(8))), "no ASTM-E57 signature");
}
