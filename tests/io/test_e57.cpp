// E57 (io/e57.hpp) on files other software wrote (../shared/data/e57: PDAL's and libE57Format's):
// the values their README gives, scans merged with their poses, an empty scan, a page whose CRC
// does not match; hostile files made from them refused with InputError.
#include <lsproj/errors.hpp>
#include "io/e57.hpp"
#include "io/format.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <variant>
#include <vector>

using namespace lsproj;

namespace {

// Whether ../shared/data/e57 is there: the case is skipped otherwise (a failure under CI).
bool reference_files_here(const std::string& dir) {
  return test::available(
      std::filesystem::exists(dir + "/A_B.e57") && std::filesystem::exists(dir + "/A4.e57"),
      "the E57 reference files (../shared/data/e57)");
}

}  // namespace

TEST_CASE("e57: the reference files read with their documented values") {
  const std::string dir = test::e57_dir();
  if (!reference_files_here(dir)) return;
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
  const std::string dir = test::e57_dir();
  if (!reference_files_here(dir)) return;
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
  refused(write("length.e57", test::with_crcs(longer)), "the header claims");
  std::string xml = a4;
  xml[24] = static_cast<char>(0xF0);
  xml[25] = static_cast<char>(0xFF);  // the XML section past the end
  refused(write("xml.e57", test::with_crcs(xml)), "XML section lies outside");
  // The XML's record count: 4 -> 9, more than the section's bits hold, and 4 -> 5, which they do
  // but its packets do not.
  const std::size_t at = a4.find("recordCount=\"4\"");
  REQUIRE(at != std::string::npos);
  std::string nine = a4, five = a4;
  nine[at + 13] = '9';
  five[at + 13] = '5';
  refused(write("nine.e57", test::with_crcs(nine)), "claims 9 records");
  refused(write("five.e57", test::with_crcs(five)), "ends after 4 of the 5 records");
  std::string offset = a4;
  const std::size_t fo = offset.find("fileOffset=\"48\"");
  REQUIRE(fo != std::string::npos);
  offset.replace(fo, 15, "fileOffset=\"99\"");  // not a section header there
  refused(write("offset.e57", test::with_crcs(offset)), "compressed vector");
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
  refused(write("pose.e57", test::with_crcs(pose)), "pose is not finite");
  refused(write("signature.e57", test::with_crcs(std::string("ASTM-E58") + a4.substr(8))),
          "no ASTM-E57 signature");
}

TEST_CASE("e57: written files read back with the same points, colours and bytes") {
  const std::string dir = test::e57_dir();
  if (!reference_files_here(dir)) return;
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
  const std::string dir = test::e57_dir();
  if (!reference_files_here(dir)) return;
  const auto [head, xml] = test::e57_head_and_xml(test::read_bytes(dir + "/A4.e57"));
  const std::string tmp = test::temp_dir("e57-xml");
  // Rebuilt with its own XML, the file reads as before: the builder is right.
  test::write_bytes(tmp + "/same.e57", test::e57_with_xml(head, xml));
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
  test::write_bytes(tmp + "/bomb.e57", test::e57_with_xml(head, bomb));
  CHECK_THROWS_AS(io::read_cloud(tmp + "/bomb.e57"), InputError);
  test::write_bytes(tmp + "/broken.e57", test::e57_with_xml(head, "<e57Root><data3D>"));
  CHECK_THROWS_AS(io::read_cloud(tmp + "/broken.e57"), InputError);
}

namespace {

// A one-scan E57 file built from parts: the prototype's fields (XML), the record count the XML
// claims, and one data packet of the given bytestreams. `section_extra` is added to the section's
// length (a lie where not 0).
std::string e57_of(const std::string& fields, std::size_t records, const std::vector<std::string>& streams,
                   std::uint64_t section_extra = 0) {
  std::string packet(6 + 2 * streams.size(), '\0');
  packet[0] = 1;
  const auto put16 = [](std::string& s, std::size_t at, std::size_t v) {
    s[at] = static_cast<char>(v & 0xFF);
    s[at + 1] = static_cast<char>(v >> 8);
  };
  put16(packet, 4, streams.size());
  for (std::size_t k = 0; k < streams.size(); ++k) put16(packet, 6 + 2 * k, streams[k].size());
  for (const std::string& s : streams) packet += s;
  while (packet.size() % 4) packet += '\0';
  put16(packet, 2, packet.size() - 1);
  std::string head(80, '\0');
  std::memcpy(&head[0], "ASTM-E57", 8);
  head[8] = 1;   // version 1.0
  head[41] = 4;  // page size 1024
  head[48] = 1;  // a compressed vector section
  const std::uint64_t length = 32 + packet.size() + section_extra, data = 80;
  std::memcpy(&head[56], &length, 8);
  std::memcpy(&head[64], &data, 8);
  head += packet;
  REQUIRE(head.size() < 1020);  // physical offsets equal logical ones
  const std::string xml =
      "<?xml version=\"1.0\"?>\n<e57Root type=\"Structure\" "
      "xmlns=\"http://www.astm.org/COMMIT/E57/2010-e57-v1.0\"><guid type=\"String\">t</guid>"
      "<data3D type=\"Vector\"><vectorChild type=\"Structure\"><points type=\"CompressedVector\" "
      "fileOffset=\"48\" recordCount=\"" +
      std::to_string(records) + "\"><prototype type=\"Structure\">" + fields +
      "</prototype></points></vectorChild></data3D></e57Root>";
  return test::e57_with_xml(head, xml);
}

template <class T>
std::string bytes_of(std::initializer_list<T> values) {
  std::string s;
  for (const T v : values) s.append(reinterpret_cast<const char*>(&v), sizeof v);
  return s;
}

}  // namespace

TEST_CASE("e57: bit widths of 0 and 64, values outside their range and byte counts that lie") {
  const std::string tmp = test::temp_dir("e57-widths");
  const auto write = [&](const std::string& name, const std::string& bytes) {
    test::write_bytes(tmp + "/" + name, bytes);
    return tmp + "/" + name;
  };
  // x: 64-bit scaled integers over all of int64; y: doubles; z: a 0-bit integer (minimum = maximum).
  const std::string fields =
      "<cartesianX type=\"ScaledInteger\" minimum=\"-9223372036854775808\" maximum=\"9223372036854775807\" "
      "scale=\"0.001\" offset=\"10\"/><cartesianY type=\"Float\"/>"
      "<cartesianZ type=\"Integer\" minimum=\"7\" maximum=\"7\"/>";
  const std::uint64_t zero = std::uint64_t{1} << 63;  // raw - minimum for the integer 0
  const std::string x = bytes_of<std::uint64_t>({zero, zero + 2500, zero - 1000});
  const std::string y = bytes_of<double>({0.5, -1.25, 3e300});
  const auto c = io::read_cloud(write("widths.e57", e57_of(fields, 3, {x, y, ""}))).cloud;
  REQUIRE(c.size() == 3);
  CHECK(c.x == std::vector<double>{10.0, 2500 * 0.001 + 10, -1000 * 0.001 + 10});
  CHECK(c.y == std::vector<double>{0.5, -1.25, 3e300});
  CHECK(c.z == std::vector<double>{7, 7, 7});

  const auto refused = [](const std::string& path, const std::string& what) {
    try {
      io::read_cloud(path);
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find(path) != std::string::npos);
      CHECK_MESSAGE(std::string(e.what()).find(what) != std::string::npos, e.what());
      return;
    }
    FAIL("read without an error: " << path);
  };
  // A 3-bit field (0 to 5) holding 7.
  const std::string small = "<cartesianX type=\"Integer\" minimum=\"0\" maximum=\"5\"/>" +
                            std::string("<cartesianY type=\"Float\"/><cartesianZ type=\"Float\"/>");
  refused(write("range.e57",
                e57_of(small, 1, {std::string(1, '\x07'), bytes_of<double>({0}), bytes_of<double>({0})})),
          "outside the field's minimum and maximum");
  // Every field of 0 bits: records that would come out of nothing.
  const std::string none =
      "<cartesianX type=\"Integer\" minimum=\"1\" maximum=\"1\"/>"
      "<cartesianY type=\"Integer\" minimum=\"2\" maximum=\"2\"/>"
      "<cartesianZ type=\"Integer\" minimum=\"3\" maximum=\"3\"/>";
  refused(write("nothing.e57", e57_of(none, 1000000, {"", "", ""})), "records of 0 bits");
  // The section's length past the end of the file.
  refused(write("section.e57", e57_of(fields, 3, {x, y, ""}, 1 << 20)), "runs past the end of the file");
  // A bytestream longer than its packet: the packet's own length, then a stream's, lie.
  std::string file = e57_of(fields, 3, {x, y, ""});
  const std::size_t packet = 80;
  std::string stream_lie = file;
  stream_lie[packet + 6] = static_cast<char>(0xF0);  // x's stream: 0x..F0 bytes
  refused(write("stream.e57", test::with_crcs(stream_lie)), "bytestreams are longer than it");
  std::string packet_lie = file;
  packet_lie[packet + 2] = static_cast<char>(0xFF);
  packet_lie[packet + 3] = static_cast<char>(0x0F);  // 4096 bytes
  refused(write("packet.e57", test::with_crcs(packet_lie)), "runs past its section's end");
  // A stream count that is not the field count.
  std::string count_lie = file;
  count_lie[packet + 4] = 2;
  refused(write("count.e57", test::with_crcs(count_lie)), "2 bytestreams for 3 fields");
}

TEST_CASE("e57: one scan picked by number, and the input's precision kept") {
  const std::string dir = test::e57_dir();
  if (!reference_files_here(dir)) return;
  const auto a4 = io::read_cloud(dir + "/A4.e57").cloud;
  const auto b2 = io::read_cloud(dir + "/B2.e57").cloud;
  const auto scan1 = io::read_cloud(dir + "/A_B.e57", 1 << 16, {1}).cloud;
  CHECK(scan1.x == a4.x);
  CHECK(scan1.find("green")->get(0) == a4.find("green")->get(0));
  CHECK(io::read_cloud(dir + "/A_B.e57", 3, {0}).cloud.x == b2.x);
  CHECK_THROWS_WITH_AS(io::read_cloud(dir + "/A_B.e57", 1 << 16, {2}), doctest::Contains("holds 2 scans"),
                       UsageError);
  const std::string tmp = test::temp_dir("e57-precision");
  test::write_bytes(tmp + "/a.ply",
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                    "property float y\nproperty float z\nend_header\n1 2 3\n");
  CHECK_THROWS_WITH_AS(io::read_cloud(tmp + "/a.ply", 1 << 16, {0}), doctest::Contains("only E57"),
                       UsageError);

  // A4's single floats stay single floats; what is written reads back with the same points.
  const auto loaded = io::read_cloud(dir + "/A4.e57");
  const auto* e = std::get_if<io::E57Layout>(&loaded.layout);
  REQUIRE(e != nullptr);
  CHECK(e->coordinates == io::E57Layout::Coordinates::float32);
  io::write_cloud(tmp + "/a4.e57", loaded.cloud, loaded.layout);
  const auto back = io::read_cloud(tmp + "/a4.e57");
  CHECK(back.cloud.x == loaded.cloud.x);
  CHECK(std::get<io::E57Layout>(back.layout).coordinates == io::E57Layout::Coordinates::float32);

  // A LAS file's scale and offset become 32-bit scaled integers: the same coordinates in half the
  // bytes of doubles, and the same scale and offset read back.
  const std::string pdal = test::pdal_dir();
  if (!std::filesystem::exists(pdal + "/simple.las")) return;
  const auto las = io::read_cloud(pdal + "/simple.las");
  io::write_cloud(tmp + "/scaled.e57", las.cloud, las.layout);
  io::write_cloud(tmp + "/doubles.e57", las.cloud, io::Layout{});
  const auto scaled = io::read_cloud(tmp + "/scaled.e57");
  CHECK(scaled.cloud.x == las.cloud.x);
  CHECK(scaled.cloud.y == las.cloud.y);
  CHECK(scaled.cloud.z == las.cloud.z);
  const auto& s = std::get<io::E57Layout>(scaled.layout);
  CHECK(s.coordinates == io::E57Layout::Coordinates::scaled);
  const auto& l = std::get<io::LasLayout>(las.layout);
  for (int k = 0; k < 3; ++k) {
    CHECK(s.scale[k] == l.scale[k]);
    CHECK(s.offset[k] == l.offset[k]);
  }
  CHECK(std::filesystem::file_size(tmp + "/scaled.e57") < std::filesystem::file_size(tmp + "/doubles.e57"));
  // A point the 32-bit integers cannot hold is refused, and nothing is written.
  Cloud far = las.cloud;
  far.x[5] = 1e12;
  CHECK_THROWS_WITH_AS(io::write_cloud(tmp + "/far.e57", far, las.layout),
                       doctest::Contains("does not fit 32-bit integers"), OutputError);
  CHECK_FALSE(std::filesystem::exists(tmp + "/far.e57"));
}

namespace {

// web-e57 (scripts/decoders.sh), the independent E57 decoder: its "x y z red green blue" lines.
std::vector<std::array<double, 6>> web_e57_points(const std::string& e57) {
  const std::string out = e57 + ".xyz";
  const std::string cmd = "NODE_PATH=" + test::decoder_modules() + " node " + std::string(LSPROJ_SOURCE_DIR) +
                          "/tests/decoders/web-e57.mjs " + e57 + " " + out + " > /dev/null 2>&1";
  std::vector<std::array<double, 6>> points;
  if (std::system(cmd.c_str()) != 0) return points;
  std::ifstream in(out);
  std::array<double, 6> p;
  while (in >> p[0] >> p[1] >> p[2] >> p[3] >> p[4] >> p[5]) points.push_back(p);
  return points;
}

}  // namespace

TEST_CASE("e57: web-e57 decodes what lsproj writes to the same coordinates and colours") {
  if (!test::available(test::exists(test::decoder_modules() + "/web-e57/package.json"),
                       "web-e57, the independent E57 decoder (scripts/decoders.sh)"))
    return;
  const std::string tmp = test::temp_dir("e57-web");
  // Doubles with full-range colours and intensity; the decoder gives colour in 8 bits, v 255 / 65535
  // rounded down.
  Cloud c;
  for (const char* n : {"red", "green", "blue", "intensity"}) c.add_attribute(n, ScalarType::u16);
  c.resize(5000);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double t = static_cast<double>(i);
    c.x[i] = 1e5 + std::sin(t) * 17.123456789;
    c.y[i] = -3.5e-3 * t;
    c.z[i] = std::cos(0.01 * t) / 3;
    for (int k = 0; k < 4; ++k)
      c.attributes[static_cast<std::size_t>(k)].set(i, (i * (97 + 131 * k)) % 65536);
  }
  const auto check = [&](const std::string& path, const Cloud& expected) {
    CAPTURE(path);
    const auto points = web_e57_points(path);
    REQUIRE(points.size() == expected.size());
    std::size_t coordinates = 0, colours = 0;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      coordinates +=
          points[i][0] == expected.x[i] && points[i][1] == expected.y[i] && points[i][2] == expected.z[i];
      if (!expected.find("red")) continue;
      for (int k = 0; k < 3; ++k)
        colours += points[i][3 + k] ==
                   std::floor(expected.attributes[static_cast<std::size_t>(k)].get(i) * 255 / 65535);
    }
    CHECK(coordinates == expected.size());
    if (expected.find("red")) CHECK(colours == 3 * expected.size());
  };
  io::write_cloud(tmp + "/doubles.e57", c, io::Layout{});
  check(tmp + "/doubles.e57", io::read_cloud(tmp + "/doubles.e57").cloud);
  CHECK(io::read_cloud(tmp + "/doubles.e57").cloud.x == c.x);
  // Scaled integers (a LAS file's precision) and single floats (E57's reference cube).
  const std::string pdal = test::pdal_dir();
  if (std::filesystem::exists(pdal + "/simple.las")) {
    const auto las = io::read_cloud(pdal + "/simple.las");
    io::write_cloud(tmp + "/scaled.e57", las.cloud, las.layout);
    check(tmp + "/scaled.e57", las.cloud);
  }
  const std::string dir = test::e57_dir();
  if (std::filesystem::exists(dir + "/ColouredCubeFloat.e57")) {
    const auto cube = io::read_cloud(dir + "/ColouredCubeFloat.e57");
    io::write_cloud(tmp + "/cube.e57", cube.cloud, cube.layout);
    check(tmp + "/cube.e57", cube.cloud);
  }
}
