// lsproj surface: the patch file, STEP, IGES, mesh and points of a fitted scan region; bad
// boundaries exit 3 naming the problem and leave no file behind.
#include "io/bspline.hpp"
#include "io/cad.hpp"
#include "io/format.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

using namespace lsproj;

namespace {

struct Scene {
  std::string dir, cloud, outline;
};

Scene write_scene(const std::string& name, const std::vector<Vec3>& outline) {
  Scene s{test::temp_dir(name), "", ""};
  s.cloud = s.dir + "/cloud.ply";
  s.outline = s.dir + "/outline.xyz";
  io::write_cloud(s.cloud, noisy_patch(PatchShape::sphere_cap, 30000, 0.003, 0.05, 11), io::Layout{});
  io::write_cloud(s.outline, cloud_of(outline), io::Layout{});
  return s;
}

}  // namespace

TEST_CASE("surface: writes the patch, its STEP, IGES, mesh and points") {
  const Scene s = write_scene("surface-cli", patch_outline(PatchShape::sphere_cap, 25));
  const bool cad = io::cad_available();
  std::vector<std::string> args = {"surface",
                                   "--cloud",
                                   s.cloud,
                                   "--boundary",
                                   s.outline,
                                   "-o",
                                   s.dir + "/patch.json",
                                   "--mesh",
                                   s.dir + "/mesh.ply",
                                   "--points",
                                   s.dir + "/used.ply",
                                   "--report",
                                   s.dir + "/report.json",
                                   "--threads",
                                   "2",
                                   "--quiet"};
  if (cad) args.insert(args.end(), {"--step", s.dir + "/patch.step", "--iges", s.dir + "/patch.igs"});
  REQUIRE(test::run_cli(args) == 0);
  const auto patch = test::read_json(s.dir + "/patch.json");
  CHECK(patch["degree_u"] == 3);
  CHECK(patch["report"]["fold_overs"] == 0);
  CHECK(patch["report"]["points_used"].get<std::size_t>() > 20000);
  const double rms = patch["report"]["rms"].get<double>();
  CHECK(rms > 0.8 * 0.003);
  CHECK(rms < 1.2 * 0.003);
  const BSplineSurface surface = io::read_surface(s.dir + "/patch.json");
  CHECK(surface.count_u == patch["control_points"].size());
  const auto used = io::read_cloud(s.dir + "/used.ply").cloud;
  CHECK(used.size() == patch["report"]["points_used"].get<std::size_t>());
  CHECK(used.find("u") != nullptr);
  CHECK(used.find("distance") != nullptr);
  CHECK(test::read_bytes(s.dir + "/mesh.ply").rfind("ply\nformat binary_little_endian 1.0", 0) == 0);
  const auto report = test::read_json(s.dir + "/report.json");
  CHECK(report["command"] == "surface");
  CHECK(report["surface"]["rms"].get<double>() == rms);
  // The same bytes on one thread.
  REQUIRE(test::run_cli({"surface", "--cloud", s.cloud, "--boundary", s.outline, "-o", s.dir + "/one.json",
                         "--threads", "1", "--quiet"}) == 0);
  CHECK(test::read_bytes(s.dir + "/one.json") == test::read_bytes(s.dir + "/patch.json"));
  if (!test::available(cad, "OpenCASCADE (STEP and IGES)")) return;
  const BSplineSurface step = io::read_cad_surface(s.dir + "/patch.step");
  CHECK(step.control == surface.control);
  CHECK(step.knots_u == surface.knots_u);
  CHECK(step.knots_v == surface.knots_v);
  CHECK(io::read_cad_surface(s.dir + "/patch.igs").control.size() == surface.control.size());
}

TEST_CASE("surface: refuses bad boundaries with exit 3 and writes nothing") {
  const auto outline = patch_outline(PatchShape::sphere_cap, 25);
  std::vector<Vec3> far = outline, open(outline.begin(), outline.begin() + 85);
  for (auto& p : far) p *= 1.5;
  const std::vector<Vec3> crossed = {
      patch_point(PatchShape::sphere_cap, 0, 0), patch_point(PatchShape::sphere_cap, 1, 1),
      patch_point(PatchShape::sphere_cap, 1, 0), patch_point(PatchShape::sphere_cap, 0, 1)};
  const std::vector<Vec3> tiny = {
      patch_point(PatchShape::sphere_cap, 0.5, 0.5), patch_point(PatchShape::sphere_cap, 0.501, 0.5),
      patch_point(PatchShape::sphere_cap, 0.501, 0.501), patch_point(PatchShape::sphere_cap, 0.5, 0.501)};
  struct Case {
    const char* name;
    std::vector<Vec3> outline;
    std::vector<std::string> extra;
  };
  const std::vector<Case> cases = {{"far", far, {}},
                                   {"open", open, {}},
                                   {"crossed", crossed, {}},
                                   {"empty", tiny, {}},
                                   {"three corners", outline, {"--corners", "0,25,50"}},
                                   {"corner out of range", outline, {"--corners", "0,25,50,100"}}};
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const Scene s = write_scene("surface-bad", c.outline);
    std::vector<std::string> args = {
        "surface", "--cloud",           s.cloud,  "--boundary", s.outline, "-o", s.dir + "/patch.json",
        "--mesh",  s.dir + "/mesh.ply", "--quiet"};
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    CHECK(test::run_cli(args) == 3);
    CHECK_FALSE(test::exists(s.dir + "/patch.json"));
    CHECK_FALSE(test::exists(s.dir + "/mesh.ply"));
    CHECK(test::list_dir(s.dir).size() == 2);  // the cloud and the outline only
  }
}
