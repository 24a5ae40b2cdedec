#include <Eigen/Geometry>
#include <lsproj/errors.hpp>
#include "io/atomic_file.hpp"
#include "io/bspline.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/las.hpp"
#include "io/ply.hpp"
#include "io/transform.hpp"
#include "io/xyz.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

using namespace lsproj;
using namespace lsproj::io;
using lsproj::test::read_bytes;
using lsproj::test::temp_dir;
using lsproj::test::write_bytes;

namespace {

// A cloud with one attribute of every scalar type and awkward values.
Cloud all_types_cloud(std::size_t n) {
  Cloud c = noisy_sphere(n, 3.0, 0.1, 5);
  const ScalarType types[] = {ScalarType::i8,  ScalarType::u8,  ScalarType::i16, ScalarType::u16,
                              ScalarType::i32, ScalarType::u32, ScalarType::f32, ScalarType::f64};
  Random rng(6);
  for (auto t : types) {
    auto& col = c.attributes[c.add_attribute("a_" + std::string(name_of(t)), t)];
    for (std::size_t i = 0; i < n; ++i)
      col.set(i, is_float(t) ? rng.normal() * 1e3 : std::floor(rng.uniform(-200, 200)));
  }
  return c;
}

void check_same(const Cloud& a, const Cloud& b) {
  REQUIRE(a.size() == b.size());
  REQUIRE(a.attributes.size() == b.attributes.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a.x[i] == b.x[i]);
    REQUIRE(a.y[i] == b.y[i]);
    REQUIRE(a.z[i] == b.z[i]);
  }
  for (std::size_t k = 0; k < a.attributes.size(); ++k) {
    CHECK(a.attributes[k].name() == b.attributes[k].name());
    REQUIRE(a.attributes[k].type() == b.attributes[k].type());
    for (std::size_t i = 0; i < a.size(); ++i)
      REQUIRE(std::memcmp(a.attributes[k].raw(i), b.attributes[k].raw(i), size_of(a.attributes[k].type())) ==
              0);
  }
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("PLY round trips in all three encodings, bit-exact for binary") {
  const auto dir = temp_dir("ply_round_trip");
  const Cloud c = all_types_cloud(1000);
  for (auto enc : {PlyEncoding::ascii, PlyEncoding::binary_le, PlyEncoding::binary_be}) {
    const std::string a = dir + "/a.ply", b = dir + "/b.ply";
    write_cloud(a, c, ply_layout_for(c, enc), 77);
    const auto loaded = read_cloud(a, 100);
    check_same(c, loaded.cloud);
    CHECK(std::get<PlyLayout>(loaded.layout).encoding == enc);
    write_cloud(b, loaded.cloud, loaded.layout, 999);  // other chunk size, same layout
    CHECK(read_bytes(a) == read_bytes(b));
  }
}

TEST_CASE("PLY: other elements, comments, property order and float coordinates pass through") {
  const auto dir = temp_dir("ply_carry");
  const std::string header =
      "ply\nformat binary_big_endian 1.0\ncomment made by hand\nobj_info scanner 7\n"
      "element vertex 3\nproperty uchar red\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
  std::string body;
  auto be_float = [&](float f) {
    std::uint8_t b[4];
    std::memcpy(b, &f, 4);
    for (int i = 3; i >= 0; --i) body.push_back(static_cast<char>(b[i]));
  };
  auto be_int = [&](std::int32_t v) {
    for (int i = 3; i >= 0; --i) body.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  };
  for (int v = 0; v < 3; ++v) {
    body.push_back(static_cast<char>(10 + v));
    be_float(1.5f * v);
    be_float(-2.25f);
    be_float(0.125f * v);
  }
  body.push_back(3), be_int(0), be_int(1), be_int(2);
  body.push_back(2), be_int(2), be_int(0);
  write_bytes(dir + "/in.ply", header + body);
  const auto loaded = read_cloud(dir + "/in.ply");
  REQUIRE(loaded.cloud.size() == 3);
  CHECK(loaded.cloud.x[2] == 3.0);
  CHECK(loaded.cloud.y[1] == -2.25);
  CHECK(loaded.cloud.z[1] == 0.125);
  CHECK(loaded.cloud.find("red")->get(2) == 12);
  write_cloud(dir + "/out.ply", loaded.cloud, loaded.layout);
  CHECK(read_bytes(dir + "/out.ply") == header + body);
}

TEST_CASE("XYZ and CSV: headers, delimiters, extra columns") {
  const auto dir = temp_dir("xyz");
  write_bytes(dir + "/plain.xyz", "# a comment\n1 2 3\n4\t5  6\n\n7 8 9.5\n");
  auto p = read_cloud(dir + "/plain.xyz");
  REQUIRE(p.cloud.size() == 3);
  CHECK(p.cloud.z[2] == 9.5);
  CHECK(p.cloud.attributes.empty());

  write_bytes(dir + "/h.csv", "intensity,X,Y,Z,label\n10,1.5,2.5,3.5,7\n20,0.1,0.2,0.3,8\n");
  auto h = read_cloud(dir + "/h.csv");
  REQUIRE(h.cloud.size() == 2);
  CHECK(h.cloud.x[0] == 1.5);
  CHECK(h.cloud.z[1] == 0.3);
  CHECK(h.cloud.find("intensity")->get(1) == 20);
  CHECK(h.cloud.find("label")->get(0) == 7);
  write_cloud(dir + "/h2.csv", h.cloud, h.layout);
  CHECK(read_bytes(dir + "/h2.csv") == "intensity,X,Y,Z,label\n10,1.5,2.5,3.5,7\n20,0.1,0.2,0.3,8\n");

  // Round trip of awkward doubles: shortest text that reads back exactly.
  Cloud c = noisy_sphere(200, 5e6, 1.0, 3);
  c.attributes[c.add_attribute("w", ScalarType::f64)].set(0, 1e-300);
  write_cloud(dir + "/r.xyz", c, Layout{});
  check_same(c, read_cloud(dir + "/r.xyz", 13).cloud);
}

TEST_CASE("LAS: every point format, versions 1.2-1.4, offsets, extra bytes, bit-exact round trip") {
  const auto dir = temp_dir("las");
  const double scale[3] = {0.001, 0.001, 0.0005}, offset[3] = {5e5, 5e6, 100.0};
  for (int format = 0; format <= 10; ++format) {
    for (int minor = 2; minor <= 4; ++minor) {
      if ((format > 5 && minor < 4) || (format > 3 && minor < 3)) continue;
      CAPTURE(format);
      CAPTURE(minor);
      const auto layout =
          las_layout(static_cast<std::uint8_t>(minor), static_cast<std::uint8_t>(format), 3, scale, offset);
      Cloud c;
      for (const auto& [name, type] : las_fields(static_cast<std::uint8_t>(format)))
        c.add_attribute(name, type);
      for (int b = 0; b < 3; ++b) c.add_attribute("extra_byte_" + std::to_string(b), ScalarType::u8);
      Random rng(format * 10 + minor);
      const std::size_t n = 500;
      c.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        // Coordinates on the scale grid, so the round trip is exact.
        c.x[i] = offset[0] + std::floor(rng.uniform(-1e6, 1e6)) * scale[0];
        c.y[i] = offset[1] + std::floor(rng.uniform(-1e6, 1e6)) * scale[1];
        c.z[i] = offset[2] + std::floor(rng.uniform(-1e5, 1e5)) * scale[2];
        for (auto& col : c.attributes) {
          const std::string& nm = col.name();
          const double hi = nm == "return_number" || nm == "number_of_returns" ? (format <= 5 ? 7 : 15)
                            : nm == "classification"                           ? (format <= 5 ? 31 : 255)
                            : nm == "scanner_channel"                          ? 3
                            : (nm == "synthetic" || nm == "key_point" || nm == "withheld" ||
                               nm == "overlap" || nm == "scan_direction_flag" || nm == "edge_of_flight_line")
                                ? 1
                                : 250;
          col.set(i, is_float(col.type()) ? rng.normal() * 100 : std::floor(rng.uniform(0, hi + 1)));
        }
      }
      const std::string a = dir + "/a.las", b = dir + "/b.las";
      {
        auto sink = open_las_sink(a, layout, c, n);
        write_chunks(*sink, c, 64);
      }
      const auto loaded = read_cloud(a, 100);
      REQUIRE(loaded.cloud.size() == n);
      for (std::size_t i = 0; i < n; ++i) {
        REQUIRE(std::abs(loaded.cloud.x[i] - c.x[i]) < 1e-6);
        REQUIRE(std::abs(loaded.cloud.y[i] - c.y[i]) < 1e-6);
        REQUIRE(std::abs(loaded.cloud.z[i] - c.z[i]) < 1e-6);
      }
      REQUIRE(loaded.cloud.attributes.size() == c.attributes.size());
      for (std::size_t k = 0; k < c.attributes.size(); ++k)
        for (std::size_t i = 0; i < n; ++i)
          REQUIRE(std::memcmp(c.attributes[k].raw(i), loaded.cloud.attributes[k].raw(i),
                              size_of(c.attributes[k].type())) == 0);
      write_cloud(b, loaded.cloud, loaded.layout, 333);
      CHECK(read_bytes(a) == read_bytes(b));

      // Header: counts and bounds match the points.
      const std::string bytes = read_bytes(a);
      auto f64 = [&](std::size_t at) {
        double v;
        std::memcpy(&v, bytes.data() + at, 8);
        return v;
      };
      auto u32 = [&](std::size_t at) {
        std::uint32_t v;
        std::memcpy(&v, bytes.data() + at, 4);
        return v;
      };
      const auto bounds = loaded.cloud.bounds();
      CHECK(f64(179) == doctest::Approx(bounds.max.x()).epsilon(1e-15));
      CHECK(f64(187) == doctest::Approx(bounds.min.x()).epsilon(1e-15));
      CHECK(f64(219) == doctest::Approx(bounds.min.z()).epsilon(1e-15));
      CHECK(u32(107) == (format <= 5 ? n : 0));
      if (minor == 4) {
        std::uint64_t n64;
        std::memcpy(&n64, bytes.data() + 247, 8);
        CHECK(n64 == n);
      }
      std::size_t first_returns = 0;
      for (std::size_t i = 0; i < n; ++i) first_returns += loaded.cloud.find("return_number")->get(i) == 1;
      CHECK(u32(111) == (format <= 5 ? first_returns : 0));
    }
  }
}

TEST_CASE("LAS: VLRs and data after the points are kept") {
  const auto dir = temp_dir("las_vlr");
  const double scale[3] = {0.01, 0.01, 0.01}, offset[3] = {0, 0, 0};
  auto layout = las_layout(4, 6, 0, scale, offset);
  // One VLR of 10 payload bytes after the header, and 7 bytes of EVLR-ish tail.
  std::vector<std::uint8_t> vlr(54 + 10, 0);
  std::memcpy(vlr.data() + 2, "lsproj_test", 11);
  vlr[20] = 10;  // record length after header
  layout.head.insert(layout.head.end(), vlr.begin(), vlr.end());
  const std::uint32_t offset_to_points = static_cast<std::uint32_t>(layout.head.size());
  std::memcpy(layout.head.data() + 96, &offset_to_points, 4);
  layout.head[100] = 1;
  layout.tail = {1, 2, 3, 4, 5, 6, 7};
  Cloud c = noisy_sphere(50, 10.0, 0.0, 1);
  for (const auto& [name, type] : las_fields(6)) c.add_attribute(name, type);
  {
    auto sink = open_las_sink(dir + "/v.las", layout, c, c.size());
    write_chunks(*sink, c);
  }
  const auto loaded = read_cloud(dir + "/v.las");
  const auto& l = std::get<LasLayout>(loaded.layout);
  CHECK(l.head.size() == offset_to_points);
  CHECK(std::memcmp(l.head.data() + 375 + 2, "lsproj_test", 11) == 0);
  CHECK(l.tail == std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6, 7});
}

TEST_CASE("bad input: truncated files, lying counts, wrong types, NaN, garbage") {
  const auto dir = temp_dir("bad");
  const Cloud c = all_types_cloud(100);
  write_cloud(dir + "/good.ply", c, ply_layout_for(c, PlyEncoding::binary_le));
  const std::string good = read_bytes(dir + "/good.ply");

  write_bytes(dir + "/trunc.ply", good.substr(0, good.size() - 10));
  CHECK(error_of([&] { read_cloud(dir + "/trunc.ply"); }).find("trunc.ply") != std::string::npos);

  // A header claiming 10^12 vertices is refused before anything is allocated for them.
  std::string lying = good;
  lying.replace(lying.find("element vertex 100"), 18, "element vertex 1000000000000");
  write_bytes(dir + "/lying.ply", lying);
  CHECK(error_of([&] { read_cloud(dir + "/lying.ply"); }).find("claims 1000000000000 vertices") !=
        std::string::npos);

  // The same lie in ascii: memory grows only with the data actually there.
  write_bytes(dir + "/lying_ascii.ply",
              "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float "
              "y\nproperty float z\nend_header\n1 2 3\n");
  CHECK(error_of([&] { read_cloud(dir + "/lying_ascii.ply"); }).find("unexpected end of file") !=
        std::string::npos);

  write_bytes(dir + "/type.ply",
              "ply\nformat ascii 1.0\nelement vertex 1\nproperty flt x\nproperty float y\nproperty float "
              "z\nend_header\n1 2 3\n");
  CHECK(error_of([&] { read_cloud(dir + "/type.ply"); }).find("line 4: unknown property type 'flt'") !=
        std::string::npos);

  write_bytes(dir + "/list.ply",
              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float "
              "z\nproperty list uchar int n\nend_header\n1 2 3 0\n");
  CHECK(error_of([&] { read_cloud(dir + "/list.ply"); }).find("is a list") != std::string::npos);

  write_bytes(dir + "/nan.ply",
              "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float "
              "z\nend_header\n1 2 3\n1 nan 3\n");
  CHECK(error_of([&] { read_cloud(dir + "/nan.ply"); }).find("line 9: coordinate y is NaN") !=
        std::string::npos);

  write_bytes(dir + "/inf.xyz", "1 2 3\n4 5 inf\n");
  CHECK(error_of([&] { read_cloud(dir + "/inf.xyz"); }).find("line 2: coordinate z is infinite") !=
        std::string::npos);

  write_bytes(dir + "/short.xyz", "1 2 3\n4 5\n");
  CHECK(error_of([&] { read_cloud(dir + "/short.xyz"); }).find("line 2: expected 3 fields, found 2") !=
        std::string::npos);

  write_bytes(dir + "/word.xyz", "1 2 3\n4 5 six\n");
  CHECK(error_of([&] { read_cloud(dir + "/word.xyz"); }).find("line 2: field 3 ('six') is not a number") !=
        std::string::npos);

  write_bytes(dir + "/garbage.ply", "this is not a ply file\n");
  CHECK(error_of([&] { read_cloud(dir + "/garbage.ply"); }).find("missing 'ply' magic") != std::string::npos);

  write_bytes(dir + "/garbage.las", std::string(400, 'x'));
  CHECK(error_of([&] { read_cloud(dir + "/garbage.las"); }).find("LASF") != std::string::npos);

  CHECK(error_of([&] { read_cloud(dir + "/missing.ply"); }).find("cannot open") != std::string::npos);
  CHECK(error_of([&] { read_cloud(dir + "/x.laz"); }).find("cannot open") !=
        std::string::npos);  // read as LAS
  CHECK(error_of([&] { read_cloud(dir + "/x.obj"); }).find("unknown point-cloud format") !=
        std::string::npos);

  // A binary NaN coordinate names the vertex.
  Cloud bad = test::make_cloud({{0, 0, 0}, {1, std::nan(""), 0}});
  write_cloud(dir + "/nan_bin.ply", bad, Layout{});
  CHECK(error_of([&] { read_cloud(dir + "/nan_bin.ply"); }).find("vertex 1: coordinate y is NaN") !=
        std::string::npos);
}

TEST_CASE("bad input: LAS counts that lie and formats that do not exist") {
  const auto dir = temp_dir("bad_las");
  const double scale[3] = {0.01, 0.01, 0.01}, offset[3] = {0, 0, 0};
  Cloud c = noisy_sphere(10, 10.0, 0.0, 1);
  for (const auto& [name, type] : las_fields(1)) c.add_attribute(name, type);
  {
    auto sink = open_las_sink(dir + "/ok.las", las_layout(2, 1, 0, scale, offset), c, c.size());
    write_chunks(*sink, c);
  }
  std::string bytes = read_bytes(dir + "/ok.las");
  std::string lie = bytes;
  const std::uint32_t huge = 4000000000u;
  std::memcpy(lie.data() + 107, &huge, 4);
  write_bytes(dir + "/lie.las", lie);
  CHECK(error_of([&] { read_cloud(dir + "/lie.las"); }).find("claims 4000000000 points") !=
        std::string::npos);
  std::string fmt = bytes;
  fmt[104] = 42;
  write_bytes(dir + "/fmt.las", fmt);
  CHECK(error_of([&] { read_cloud(dir + "/fmt.las"); }).find("unknown point data format 42") !=
        std::string::npos);
  std::string laz = bytes;
  laz[104] = static_cast<char>(0x80 | 1);
  write_bytes(dir + "/laz.las", laz);
  CHECK(error_of([&] { read_cloud(dir + "/laz.las"); }).find("LAZ") != std::string::npos);
  write_bytes(dir + "/short.las", bytes.substr(0, 100));
  CHECK(error_of([&] { read_cloud(dir + "/short.las"); }).find("too short") != std::string::npos);
}

TEST_CASE("unwritable outputs raise OutputError and leave nothing behind") {
  const auto dir = temp_dir("unwritable");
  const Cloud c = test::make_cloud({{0, 0, 0}});
  CHECK_THROWS_AS(write_cloud(dir + "/no/such/dir/out.ply", c, Layout{}), OutputError);
  {
    auto sink = open_sink(dir + "/partial.ply", c, 1, Layout{}, c.bounds());
    // destroyed without commit: no file, no temporary
  }
  CHECK(test::list_dir(dir).empty());
  {
    // An open output is an unnamed file (O_TMPFILE) that not even SIGKILL can leave behind; where
    // the file system lacks it, a named temporary that a SIGINT/SIGTERM handler removes.
    AtomicFile open_output(dir + "/interrupted.ply");
    open_output.write("partial");
    CHECK(test::list_dir(dir).size() <= 1);
    remove_open_temporaries();
    CHECK(test::list_dir(dir).empty());
  }
  // A coordinate that the LAS scale cannot hold is an output error, not a silent wrap.
  const double scale[3] = {1e-9, 1e-9, 1e-9}, offset[3] = {0, 0, 0};
  Cloud far = test::make_cloud({{1e6, 0, 0}});
  for (const auto& [name, type] : las_fields(0)) far.add_attribute(name, type);
  auto sink = open_las_sink(dir + "/far.las", las_layout(2, 0, 0, scale, offset), far, 1);
  CHECK_THROWS_AS(write_chunks(*sink, far), OutputError);
}

TEST_CASE("transform files: round trip, and every malformed file named with its line") {
  const auto dir = lsproj::test::temp_dir("transform");
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Vec3(0, 0.6, 0.8)).toRotationMatrix();
  t.topRightCorner<3, 1>() = Vec3(1.5, -2e6, 1e-9);
  io::write_transform(dir + "/t.txt", t);
  CHECK(io::read_transform(dir + "/t.txt") == t);
  auto bad = [&](const std::string& text, const std::string& expect) {
    lsproj::test::write_bytes(dir + "/b.txt", text);
    try {
      io::read_transform(dir + "/b.txt");
      FAIL("accepted: " << text);
    } catch (const InputError& e) {
      CHECK_MESSAGE(std::string(e.what()).find(expect) != std::string::npos, e.what());
      CHECK(std::string(e.what()).find(dir + "/b.txt") != std::string::npos);
    }
  };
  bad("1 0 0 0\n0 1 0 0\n0 0 1 0\n", "needs 4 rows");
  bad("1 0 0 0\n0 1 0\n0 0 1 0\n0 0 0 1\n", "line 2");
  bad("1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n", "'x' is not a finite number");
  bad("1 0 0 0\n0 1 0 0\n0 0 1 nan\n0 0 0 1\n", "not a finite number");
  bad("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n", "last row");
  bad("2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", "not a rotation");
  bad("-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", "not a rotation");
  bad("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n0 0 0 1\n", "more than 4 rows");
  bad("1 0 0 0 0\n", "more than 4 numbers");
  bad(std::string(5000, '1'), "longer than the limit");
  lsproj::test::write_bytes(dir + "/c.txt", "# a comment\n1 0 0 0\n\n0 1 0 0 # x\n0 0 1 0\n0 0 0 1\n");
  CHECK(io::read_transform(dir + "/c.txt") == Eigen::Matrix4d::Identity());
  CHECK_THROWS_AS(io::read_transform(dir + "/missing.txt"), InputError);
}

TEST_CASE("images: PGM P2/P5 at 8 and 16 bits and PNG read, bad images named with their position") {
  const auto dir = lsproj::test::temp_dir("images");
  lsproj::test::write_bytes(dir + "/a.pgm", "P2\n# c\n3 2\n9\n0 1 2\n3 4 9\n");
  const auto a = io::read_grey_image(dir + "/a.pgm");
  CHECK(a.width == 3);
  CHECK(a.height == 2);
  CHECK(a.max_value == 9);
  CHECK(a.at(2, 1) == 9);
  CHECK(a.at(1, 0) == 1);
  lsproj::test::write_bytes(dir + "/b.pgm",
                            std::string("P5 2 1 65535\n") + '\x01' + '\x02' + '\xff' + '\xfe');
  const auto b = io::read_grey_image(dir + "/b.pgm");
  CHECK(b.at(0, 0) == 258);
  CHECK(b.at(1, 0) == 65534);
  io::Picture pic(4, 3, {10, 10, 10});
  pic.dot(1, 1, 0.0, {200, 200, 200});
  pic.write_png(dir + "/c.png");
  const auto c = io::read_grey_image(dir + "/c.png");
  CHECK(c.width == 4);
  CHECK(c.at(1, 1) == 200);
  CHECK(c.at(0, 0) == 10);
  const Cloud on = io::image_cloud(c, 100);
  REQUIRE(on.size() == 1);
  CHECK(on.x[0] == 1.0);
  auto bad = [&](const std::string& name, const std::string& bytes, const std::string& expect) {
    lsproj::test::write_bytes(dir + "/" + name, bytes);
    try {
      io::read_grey_image(dir + "/" + name);
      FAIL("accepted " << name);
    } catch (const InputError& e) {
      CHECK_MESSAGE(std::string(e.what()).find(expect) != std::string::npos, e.what());
    }
  };
  bad("t.pgm", "P5 4 4 255\nabc", "truncated");
  bad("h.pgm", "P5 99999999 99999999 255\n", "out of range");
  bad("m.pgm", "P6 1 1 255\n\x01", "not a PGM");
  bad("v.pgm", "P2 2 1 9\n1 10\n", "above the maximum");
  bad("z.pgm", "P2 0 1 9\n", "out of range");
  const std::string png = lsproj::test::read_bytes(dir + "/c.png");
  bad("t.png", png.substr(0, png.size() / 2), "bad PNG");
  bad("x.png", "not a png at all", "not a PNG");
  bad("x.bmp", "BM", "unknown image extension");
}

TEST_CASE("curve files: B-spline JSON read and checked") {
  const auto dir = lsproj::test::temp_dir("bspline");
  lsproj::test::write_bytes(
      dir + "/c.json",
      R"({"degree": 2, "knots": [0, 0, 0, 1, 1, 1], "control_points": [[0, 0, 0], [1, 1], [2, 0, 3]]})");
  const auto c = io::read_bspline(dir + "/c.json");
  CHECK(c.degree == 2);
  CHECK(c.control[1] == Vec3(1, 1, 0));
  auto bad = [&](const std::string& text, const std::string& expect) {
    lsproj::test::write_bytes(dir + "/b.json", text);
    try {
      io::read_bspline(dir + "/b.json");
      FAIL("accepted: " << text);
    } catch (const InputError& e) {
      CHECK_MESSAGE(std::string(e.what()).find(expect) != std::string::npos, e.what());
    }
  };
  bad("{\"degree\": 2,", "not valid JSON");
  bad(R"({"knots": [0, 1], "control_points": []})", "'degree'");
  bad(R"({"degree": 2, "knots": [0, 0, 0, 1, 1], "control_points": [[0, 0], [1, 1], [2, 0]]})",
      "expected 6 knots");
  bad(R"({"degree": 2, "knots": [0, 0, 0, 1, 1, 1], "control_points": [[0, 0], [1, "a"], [2, 0]]})",
      "control_points[1]");
  bad(R"({"degree": 2, "knots": [0, 0, 1, 0, 1, 1], "control_points": [[0, 0], [1, 1], [2, 0]]})",
      "decrease");
  bad(R"([1, 2])", "JSON object");
}

TEST_CASE("LAS 1.0 and 1.1: read like 1.2 and written back in their own version") {
  const auto dir = temp_dir("las_old");
  // A 1.2 file of format 1 turned into 1.0 (with its 0xDDCC point data signature) and 1.1.
  const double scale[3] = {0.01, 0.01, 0.01}, offset[3] = {0, 0, 0};
  Cloud c;
  for (const auto& [name, type] : las_fields(1)) c.add_attribute(name, type);
  for (int i = 0; i < 5; ++i) c.push_point(i, 2.0 * i, 0.5 * i);
  write_cloud(dir + "/v12.las", c, las_layout(2, 1, 0, scale, offset));
  const std::string v12 = read_bytes(dir + "/v12.las");
  const std::uint32_t offset_12 = 227;
  std::string v11 = v12, v10 = v12.substr(0, offset_12) + "\xcc\xdd" + v12.substr(offset_12);
  v11[25] = 1;
  v10[25] = 0;
  const std::uint32_t offset_10 = offset_12 + 2;
  std::memcpy(v10.data() + 96, &offset_10, 4);
  for (const auto& [name, bytes] : {std::pair<std::string, std::string>{"v11.las", v11}, {"v10.las", v10}}) {
    CAPTURE(name);
    write_bytes(dir + "/" + name, bytes);
    const auto r = read_cloud(dir + "/" + name);
    REQUIRE(r.cloud.size() == 5);
    for (std::size_t i = 0; i < 5; ++i) CHECK(r.cloud.point(i) == c.point(i));
    write_cloud(dir + "/out.las", r.cloud, r.layout);
    CHECK(read_bytes(dir + "/out.las") == bytes);  // version, signature and all
  }
  std::string bad = v11;
  bad[104] = 2;  // RGB: no such format in LAS 1.1
  write_bytes(dir + "/bad.las", bad);
  CHECK_THROWS_WITH_AS(read_cloud(dir + "/bad.las"), doctest::Contains("does not exist in LAS 1.1"),
                       InputError);
}

TEST_CASE("LAS 1.0 and 1.1: PDAL's permutations of one file in every version read to the same points") {
  const std::string pdal = test::pdal_dir() + "/permutations";
  if (!test::available(test::exists(pdal + "/1.2_0.las"), "the PDAL corpus at " + pdal)) return;
  for (const char* format : {"0", "1"}) {
    const auto ref = read_cloud(pdal + "/1.2_" + format + ".las").cloud;
    for (const char* version : {"1.0_", "1.1_"}) {
      const auto old = read_cloud(pdal + "/" + version + format + ".las").cloud;
      REQUIRE(old.size() == ref.size());
      for (std::size_t i = 0; i < ref.size(); ++i) CHECK(old.point(i) == ref.point(i));
    }
  }
}

TEST_CASE("PTS: the first line's point count is recognised and checked, columns named, written back") {
  const auto dir = temp_dir("pts");
  const std::string text = "3\n1 2 3 -40 255 0 10\n4 5 6 -20 0 255 20\n7 8 9 0 1 2 3\n";
  write_bytes(dir + "/a.pts", text);
  const auto r = read_cloud(dir + "/a.pts");
  REQUIRE(r.cloud.size() == 3);
  CHECK(r.cloud.point(2) == Vec3(7, 8, 9));
  for (const char* name : {"intensity", "red", "green", "blue"}) CHECK(r.cloud.find(name) != nullptr);
  CHECK(r.cloud.find("red")->get(0) == 255);
  CHECK(describe(r.layout).find("point count line") != std::string::npos);
  write_cloud(dir + "/b.pts", r.cloud, r.layout);
  CHECK(read_bytes(dir + "/b.pts") == text);
  write_bytes(dir + "/short.pts", "4\n1 2 3 10\n4 5 6 20\n");
  CHECK_THROWS_WITH_AS(read_cloud(dir + "/short.pts"), doctest::Contains("gives 4 points but 2 follow"),
                       InputError);
  write_bytes(dir + "/long.pts", "1\n1 2 3\n4 5 6\n");
  CHECK_THROWS_WITH_AS(read_cloud(dir + "/long.pts"), doctest::Contains("gives 1 points but 2 follow"),
                       InputError);
  write_bytes(dir + "/xyz.pts", "1 2 3\n");  // no count line: plain XYZ
  CHECK(read_cloud(dir + "/xyz.pts").cloud.size() == 1);
}
