// STEP and IGES (io/cad.hpp) and the surface JSON: surfaces of many magnitudes rounded by
// round_for_cad are read back from STEP with exactly the JSON's numbers, from IGES to its digits.
#include "io/bspline.hpp"
#include "io/cad.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <lsproj/errors.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <fstream>

using namespace lsproj;

namespace {

BSplineSurface random_surface(double scale, double offset, std::uint64_t seed) {
  Random rng(seed);
  BSplineSurface s = clamped_surface(3, 2, 7, 5);
  for (auto& c : s.control)
    c = Vec3(offset + scale * rng.uniform(-1, 1), -offset + scale * rng.uniform(-1, 1),
             scale * rng.uniform(-1, 1));
  return io::round_for_cad(s);
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

}  // namespace

TEST_CASE("cad: STEP holds the JSON's numbers exactly, IGES to 9 decimals") {
  if (!test::available(io::cad_available(), "OpenCASCADE (STEP and IGES)")) return;
  const std::string dir = test::temp_dir("cad");
  int seed = 1;
  for (const double scale : {1e-4, 0.3, 1.0, 77.0, 1234.5, 1e6})
    for (const double offset : {0.0, 0.25, 5e5}) {
      CAPTURE(scale);
      CAPTURE(offset);
      const BSplineSurface s = random_surface(scale, offset, static_cast<std::uint64_t>(seed++));
      write_file(dir + "/s.step", io::step_text(s, "s.step"));
      const BSplineSurface back = io::read_cad_surface(dir + "/s.step");
      REQUIRE(back.count_u == s.count_u);
      REQUIRE(back.count_v == s.count_v);
      CHECK(back.degree_u == 3);
      CHECK(back.degree_v == 2);
      CHECK(back.knots_u == s.knots_u);
      CHECK(back.knots_v == s.knots_v);
      std::size_t differ = 0;
      for (std::size_t i = 0; i < s.control.size(); ++i) differ += back.control[i] != s.control[i];
      CHECK(differ == 0);
      // The JSON says the same to the last digit.
      nlohmann::ordered_json j = io::surface_json(s);
      write_file(dir + "/s.json", j.dump());
      const BSplineSurface from_json = io::read_surface(dir + "/s.json");
      CHECK(from_json.control == s.control);
      CHECK(from_json.knots_u == s.knots_u);

      write_file(dir + "/s.igs", io::iges_text(s, "s.igs"));
      const BSplineSurface iges = io::read_cad_surface(dir + "/s.igs");
      REQUIRE(iges.control.size() == s.control.size());
      double worst = 0;
      for (std::size_t i = 0; i < s.control.size(); ++i)
        for (int d = 0; d < 3; ++d) {
          const double x = s.control[i][d], y = iges.control[i][d];
          worst = std::max(worst, std::abs(x - y) / std::max(std::abs(x), 1.0));
        }
      CHECK(worst < 1e-9);
    }
}

TEST_CASE("cad: round_for_cad keeps 10 significant digits, a file with no surface is refused") {
  CHECK(io::round_for_cad(1.0 / 3) == 0.3333333333);
  CHECK(io::round_for_cad(-123456.789012345) == -123456.789);
  CHECK(io::round_for_cad(0.0) == 0.0);
  if (!test::available(io::cad_available(), "OpenCASCADE (STEP and IGES)")) return;
  const std::string dir = test::temp_dir("cad-bad");
  write_file(dir + "/bad.step", "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\nENDSEC;\nEND-ISO-10303-21;\n");
  CHECK_THROWS_AS(io::read_cad_surface(dir + "/bad.step"), InputError);
}
