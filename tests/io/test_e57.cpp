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
  return env ? env
             : (std::filesystem::path(LSPROJ_SOURCE_DIR).parent_path() / "shared" / "data" / "e57").string();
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
    for (int k = 0; k < 4; ++k)
      bytes[page + 1020 + static_cast<std::size_t>(k)] = static_cast<char>(c >> (24 - 8 * k));
  }
  return bytes;
}

}  // namespace

TEST_CASE("e57: the reference files read with their documented values") {
  const std::string dir = e57_dir();
  if (!test::available(std::filesystem::exists(dir + "/A4.e57"),
                       "the E57 reference files (../shared/data/e57)"))
    return;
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
  if (!test::available(std::filesystem::exists(dir + "/A4.e57"),
                       "the E57 reference files (../shared/data/e57)"))
    return;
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
  const std::string description =
      "<description type=\"String\"><![CDATA[Created by CloudCompare v2.10-beta]]></description>";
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

namespace {

// The logical bytes of an E57 file (its pages without their CRCs).
std::string logical_bytes(const std::string& file) {
  std::string out;
  for (std::size_t page = 0; page + 1024 <= file.size(); page += 1024) out += file.substr(page, 1020);
  return out;
}

// An E57 file of the logical bytes `head` (file header and binary sections, physical offsets kept)
// followed by `xml`, with the header's XML offset and lengths set and every page's CRC.
std::string e57_with_xml(const std::string& head, const std::string& xml) {
  std::string logical = head + xml;
  logical.resize((logical.size() + 1019) / 1020 * 1020, '\0');
  std::string file;
  for (std::size_t k = 0; k < logical.size(); k += 1020)
    file += logical.substr(k, 1020) + std::string(4, '\0');
  const auto put64 = [&](std::size_t at, std::uint64_t v) { std::memcpy(&file[at], &v, 8); };
  const std::uint64_t xml_physical = head.size() / 1020 * 1024 + head.size() % 1020;
  put64(16, file.size());
  put64(24, xml_physical);
  put64(32, xml.size());
  return with_crcs(file);
}

}  // namespace

TEST_CASE("e57: written files read back with the same points, colours and bytes") {
  const std::string dir = e57_dir();
  if (!test::available(std::filesystem::exists(dir + "/A4.e57"),
                       "the E57 reference files (../shared/data/e57)"))
    return;
  const std::string tmp = test::temp_dir("e57-write");
  for (const char* name : {"A4", "A_B", "ColouredCubeFloat", "ZeroPoints"}) {
    CAPTURE(name);
    const auto in = io::read_cloud(dir + "/" + name + ".e57").cloud;
    io::write_cloud(tmp + "/out.e57", in, io::Layout{});
    const auto back = io::read_cloud(tmp + "/out.e57").cloud;
    CHECK(back.x == in.x);
    CHECK(back.y == in.y);
    CHECK(back.z == in.z);
    REQUIRE(back.attributes.size() == in.attributes.size());
    for (std::size_t k = 0; k < in.attributes.size(); ++k) {
      CHECK(back.attributes[k].name() == in.attributes[k].name());
      for (std::size_t i = 0; i < in.size(); ++i) CHECK(back.attributes[k].get(i) == in.attributes[k].get(i));
    }
    // The same points give the same bytes (the GUID comes from them), in any chunk size.
    io::write_cloud(tmp + "/again.e57", in, io::Layout{}, 3);
    CHECK(test::read_bytes(tmp + "/again.e57") == test::read_bytes(tmp + "/out.e57"));
  }
  // A LAS file's coordinates and colours through E57 and back.
  const std::string pdal = test::pdal_dir();
  if (std::filesystem::exists(pdal + "/simple.las")) {
    const auto las = io::read_cloud(pdal + "/simple.las").cloud;
    io::write_cloud(tmp + "/simple.e57", las, io::Layout{});
    const auto e57 = io::read_cloud(tmp + "/simple.e57").cloud;
    CHECK(e57.x == las.x);
    CHECK(e57.z == las.z);
    for (const char* c : {"red", "green", "blue", "intensity"})
      for (std::size_t i = 0; i < las.size(); ++i) CHECK(e57.find(c)->get(i) == las.find(c)->get(i));
  }
}

TEST_CASE("e57: an XML bomb and malformed XML are refused quickly, in bounded memory") {
  const std::string dir = e57_dir();
  if (!test::available(std::filesystem::exists(dir + "/A4.e57"),
                       "the E57 reference files (../shared/data/e57)"))
    return;
  const std::string a4 = test::read_bytes(dir + "/A4.e57");
  const std::string logical = logical_bytes(a4);
  const std::uint64_t xml_physical = [&] {
    std::uint64_t v;
    std::memcpy(&v, a4.data() + 24, 8);
    return v;
  }();
  const std::string head = logical.substr(0, xml_physical / 1024 * 1020 + xml_physical % 1024);
  const std::string tmp = test::temp_dir("e57-xml");
  // Rebuilt with its own XML, the file reads as before: the builder is right.
  const std::string xml = logical.substr(head.size(), [&] {
    std::uint64_t v;
    std::memcpy(&v, a4.data() + 32, 8);
    return v;
  }());
  test::write_bytes(tmp + "/same.e57", e57_with_xml(head, xml));
  CHECK(io::read_cloud(tmp + "/same.e57").cloud.size() == 4);
  // Billion laughs: the entities are not expanded (no DTD is read), the root is not an e57Root.
  std::string bomb = "<?xml version=\"1.0\"?>\n<!DOCTYPE e57Root [<!ENTITY a \"aaaaaaaaaa\">";
  for (int k = 1; k < 10; ++k) {
    std::string refs;  // ten references to the entity before
    for (int j = 0; j < 10; ++j) refs += "&" + std::string(1, static_cast<char>('a' + k - 1)) + ";";
    bomb += "<!ENTITY " + std::string(1, static_cast<char>('a' + k)) + " \"" + refs + "\">";
  }
  bomb +=
      "]>\n<e57Root type=\"Structure\"><data3D "
      "type=\"Vector\"><vectorChild><name>&j;</name></vectorChild></data3D></e57Root>";
  test::write_bytes(tmp + "/bomb.e57", e57_with_xml(head, bomb));
  CHECK_THROWS_AS(io::read_cloud(tmp + "/bomb.e57"), InputError);
  test::write_bytes(tmp + "/broken.e57", e57_with_xml(head, "<e57Root><data3D>"));
  CHECK_THROWS_AS(io::read_cloud(tmp + "/broken.e57"), InputError);
}
