// Mutation fuzzing of every reader: damaged files must either read or fail with an InputError
// naming the file; never crash, hang, or throw anything else.
#include <lsproj/errors.hpp>
#include "io/bspline.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/las.hpp"
#include "io/ply.hpp"
#include "io/transform.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <functional>

using namespace lsproj;
using namespace lsproj::io;

namespace {

std::string mutate(const std::string& seed, Random& rng) {
  std::string s = seed;
  const int edits = 1 + static_cast<int>(rng.uniform() * 4);
  for (int e = 0; e < edits && !s.empty(); ++e) {
    const std::size_t at = static_cast<std::size_t>(rng.uniform() * s.size());
    switch (static_cast<int>(rng.uniform() * 6)) {
      case 0:
        s[at] = static_cast<char>(rng.uniform() * 256);
        break;  // random byte
      case 1:
        s[at] = static_cast<char>(s[at] ^ (1 << static_cast<int>(rng.uniform() * 8)));
        break;  // bit flip
      case 2:
        s.resize(at);
        break;  // truncation
      case 3:
        s.insert(at, std::string(1 + static_cast<std::size_t>(rng.uniform() * 8),
                                 static_cast<char>(rng.uniform() * 256)));
        break;
      case 4:
        s.erase(at, 1 + static_cast<std::size_t>(rng.uniform() * 16));
        break;
      case 5: {  // a digit becomes a large number: lying counts
        const auto d = s.find_first_of("0123456789", at);
        if (d != std::string::npos) s.replace(d, 1, "99999999999");
        break;
      }
    }
  }
  return s;
}

// Reads a file the way one reader does; throws InputError on bad input.
using Reader = std::function<void(const std::string& path, Random& rng)>;

void read_points(const std::string& path, Random& rng) {
  read_cloud(path, 1 + static_cast<std::size_t>(rng.uniform() * 64));
}

void fuzz(const std::string& dir, const std::string& name, const std::string& seed, int rounds,
          const Reader& reader = read_points) {
  Random rng(std::hash<std::string>{}(name));
  const std::string path = dir + "/" + name;
  int read_ok = 0, rejected = 0;
  for (int k = 0; k < rounds; ++k) {
    test::write_bytes(path, mutate(seed, rng));
    try {
      reader(path, rng);
      ++read_ok;
    } catch (const InputError& e) {
      ++rejected;
      REQUIRE(std::string(e.what()).find(path) == 0);
    }
  }
  MESSAGE(name << ": " << read_ok << " read, " << rejected << " rejected with a message");
  CHECK(rejected > 0);
}

}  // namespace

TEST_CASE("fuzz: every reader survives damaged files") {
  const auto dir = test::temp_dir("fuzz");
  Cloud c = noisy_sphere(40, 1.0, 0.01, 1);
  c.attributes[c.add_attribute("intensity", ScalarType::u16)].set(3, 7);
  for (auto enc : {PlyEncoding::ascii, PlyEncoding::binary_le, PlyEncoding::binary_be}) {
    auto layout = ply_layout_for(c, enc);
    PlyElement face;
    face.name = "face";
    face.count = 2;
    face.properties.push_back({"vertex_indices", ScalarType::i32, "int", true, ScalarType::u8, "uchar"});
    if (enc == PlyEncoding::ascii) {
      const std::string body = "3 0 1 2\n3 2 1 0\n";
      face.data.assign(body.begin(), body.end());
    } else {
      if (enc == PlyEncoding::binary_be)
        face.data = {3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2, 3, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 0};
      else
        face.data = {3, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 2, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0};
    }
    layout.elements.push_back(face);
    write_cloud(dir + "/seed.ply", c, layout);
    fuzz(dir, "fuzz_" + std::to_string(static_cast<int>(enc)) + ".ply", test::read_bytes(dir + "/seed.ply"),
         3000);
  }
  write_cloud(dir + "/seed.csv", c, Layout{});
  fuzz(dir, "fuzz.csv", test::read_bytes(dir + "/seed.csv"), 3000);
  write_cloud(dir + "/seed.xyz", c, Layout{});
  fuzz(dir, "fuzz.xyz", test::read_bytes(dir + "/seed.xyz"), 3000);
  for (int format : {0, 3, 6, 10}) {
    Cloud l = noisy_sphere(40, 1.0, 0.01, 1);
    for (const auto& [name, type] : las_fields(static_cast<std::uint8_t>(format)))
      l.add_attribute(name, type);
    const double scale[3] = {1e-4, 1e-4, 1e-4}, offset[3] = {0, 0, 0};
    {
      auto sink = open_las_sink(
          dir + "/seed.las",
          las_layout(format >= 6 ? 4 : 3, static_cast<std::uint8_t>(format), 2, scale, offset), l, l.size());
      write_chunks(*sink, l);
    }
    fuzz(dir, "fuzz_" + std::to_string(format) + ".las", test::read_bytes(dir + "/seed.las"), 3000);
  }
}

TEST_CASE("fuzz: image, curve and transform readers survive damaged files") {
  const auto dir = test::temp_dir("fuzz_other");
  GreyImage g;
  g.width = 9;
  g.height = 7;
  for (int i = 0; i < 63; ++i) g.pixel.push_back(static_cast<std::uint16_t>(i * 4));
  std::string p5 = "P5\n# seed\n9 7\n255\n", p2 = "P2\n9 7\n255\n", p16 = "P5 9 7 65535\n";
  for (auto v : g.pixel) {
    p5 += static_cast<char>(v);
    p2 += std::to_string(v) + " ";
    p16 += static_cast<char>(0);
    p16 += static_cast<char>(v);
  }
  auto image = [](const std::string& path, Random&) { read_grey_image(path); };
  fuzz(dir, "fuzz5.pgm", p5, 2000, image);
  fuzz(dir, "fuzz2.pgm", p2, 2000, image);
  fuzz(dir, "fuzz16.pgm", p16, 2000, image);
  Picture pic(9, 7);
  pic.line(0, 0, 8, 6, 1.0, {200, 10, 10});
  pic.write_png(dir + "/seed.png");
  fuzz(dir, "fuzz.png", test::read_bytes(dir + "/seed.png"), 3000, image);
  const std::string curve =
      R"({"degree": 3, "knots": [0, 0, 0, 0, 1, 2, 2, 2, 2], )"
      R"("control_points": [[0, 0, 0], [1, 2, 0], [2, 0, 1], [3, 1, 0], [4, 0]], "closed": false})";
  fuzz(dir, "fuzz.json", curve, 2000, [](const std::string& path, Random&) { read_bspline(path); });
  fuzz(dir, "fuzz_t.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1 -2e3\n0 0 0 1\n", 2000,
       [](const std::string& path, Random&) { read_transform(path); });
}
