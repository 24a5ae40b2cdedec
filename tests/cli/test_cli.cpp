#include "cli/command.hpp"
#include "engine/lsp.hpp"
#include "engine/params.hpp"
#include "engine/spacing.hpp"
#include "io/format.hpp"
#include "io/image.hpp"
#include "io/las.hpp"
#include "io/ply.hpp"
#include "io/transform.hpp"
#include "kernels/weights.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>

using namespace lsproj;
using lsproj::test::exists;
using lsproj::test::list_dir;
using lsproj::test::read_bytes;
using lsproj::test::read_json;
using lsproj::test::run_cli;
using lsproj::test::temp_dir;

namespace {

// What a shell command prints on stdout (it must exit 0).
std::string command_output(const std::string& cmd) {
  std::FILE* pipe = ::popen(cmd.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string out;
  char buf[4096];
  for (std::size_t got; (got = std::fread(buf, 1, sizeof buf, pipe)) > 0;) out.append(buf, got);
  CHECK(::pclose(pipe) == 0);
  return out;
}

// A small noisy scan with attributes, as PLY (binary), CSV and LAS.
void write_scans(const std::string& dir) {
  Cloud c = noisy_wave(1500, 0.1, 0.004, 3);
  const std::size_t red_index = c.add_attribute("red", ScalarType::u8);
  const std::size_t quality_index = c.add_attribute("quality", ScalarType::f32);
  auto& red = c.attributes[red_index];  // references taken after the last add_attribute
  auto& q = c.attributes[quality_index];
  for (std::size_t i = 0; i < c.size(); ++i) {
    red.set(i, static_cast<double>(i % 256));
    q.set(i, 0.5 * static_cast<double>(i));
  }
  io::write_cloud(dir + "/scan.ply", c, io::Layout{});
  io::write_cloud(dir + "/scan.csv", c, io::Layout{});
  Cloud l = noisy_wave(1500, 0.1, 0.004, 3);
  for (const auto& [name, type] : io::las_fields(3)) l.add_attribute(name, type);
  for (std::size_t i = 0; i < l.size(); ++i) l.find("intensity")->set(i, static_cast<double>(i));
  const double scale[3] = {1e-6, 1e-6, 1e-6}, offset[3] = {0.5, 0.5, 0.0};
  auto sink = io::open_las_sink(dir + "/scan.las", io::las_layout(2, 3, 0, scale, offset), l, l.size());
  io::write_chunks(*sink, l);
}

}  // namespace

TEST_CASE("thin: the same output bytes for 1 and 2 threads and any chunk size, in every format") {
  const auto dir = temp_dir("cli_thin_det");
  write_scans(dir);
  for (const std::string ext : {"ply", "csv", "las"}) {
    CAPTURE(ext);
    const std::string in = dir + "/scan." + ext, a = dir + "/a." + ext, b = dir + "/b." + ext;
    REQUIRE(run_cli({"thin", in, "-o", a, "--threads", "1", "--quiet"}) == 0);
    REQUIRE(run_cli({"thin", in, "-o", b, "--threads", "2", "--chunk-size", "7", "--block-size", "3",
                     "--quiet"}) == 0);
    CHECK(read_bytes(a) == read_bytes(b));
    CHECK(read_bytes(a) != read_bytes(in));  // points did move
  }
}

TEST_CASE("thin keeps every attribute, the point order and the format") {
  const auto dir = temp_dir("cli_thin_keep");
  write_scans(dir);
  for (const std::string ext : {"ply", "csv", "las"}) {
    CAPTURE(ext);
    const std::string in = dir + "/scan." + ext, out = dir + "/out." + ext;
    REQUIRE(run_cli({"thin", in, "-o", out, "--quiet"}) == 0);
    const auto before = io::read_cloud(in), after = io::read_cloud(out);
    REQUIRE(after.cloud.size() == before.cloud.size());
    REQUIRE(after.cloud.attributes.size() == before.cloud.attributes.size());
    CHECK(after.layout.index() == before.layout.index());
    for (std::size_t k = 0; k < before.cloud.attributes.size(); ++k)
      for (std::size_t i = 0; i < before.cloud.size(); ++i)
        REQUIRE(before.cloud.attributes[k].get(i) == after.cloud.attributes[k].get(i));
    // Order: each output point is the projection of the input point at the same index.
    const auto prm = resolve(Params{}, estimate_spacing(before.cloud.view()));
    DirectScratch s;
    for (std::size_t i = 0; i < before.cloud.size(); i += 97) {
      const auto r = project_lsp_direct(before.cloud.view(), before.cloud.point(i), prm, s);
      // LAS stores 1e-6 steps; elsewhere the fast path equals the direct one up to re-association.
      CHECK((r.point - after.cloud.point(i)).norm() <
            (ext == "las" ? 1e-6 : 1e-12 * before.cloud.bounds().diagonal()));
    }
  }
}

TEST_CASE("project: OUT.ply holds x y z nx ny nz t iterations support stop per query, in order") {
  const auto dir = temp_dir("cli_project");
  write_scans(dir);
  std::ofstream(dir + "/q.xyz") << "0.5 0.5 0.3\n0.25 0.7 -0.2\n0.9 0.1 0.05\n5 5 5\n";
  REQUIRE(run_cli({"project", "--cloud", dir + "/scan.ply", "--queries", dir + "/q.xyz", "-o", dir + "/p.ply",
                   "--report", dir + "/r.json", "--quiet"}) == 0);
  const auto out = io::read_cloud(dir + "/p.ply");
  const auto& layout = std::get<io::PlyLayout>(out.layout);
  std::vector<std::string> names;
  for (const auto& p : layout.elements[layout.vertex].properties) names.push_back(p.name + ":" + p.type_name);
  CHECK(names == std::vector<std::string>{"x:double", "y:double", "z:double", "nx:double", "ny:double",
                                          "nz:double", "t:double", "iterations:uint", "support:uint",
                                          "stop:uchar"});
  const auto cloud = io::read_cloud(dir + "/scan.ply").cloud;
  const auto queries = io::read_cloud(dir + "/q.xyz").cloud;
  const auto prm = resolve(Params{}, estimate_spacing(cloud.view()));
  DirectScratch s;
  REQUIRE(out.cloud.size() == 4);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto r = project_lsp_direct(cloud.view(), queries.point(i), prm, s);
    // The fast path equals the direct evaluation up to re-association (queries reach x = 5).
    const double tol = 1e-12 * 10.0;
    CHECK((out.cloud.point(i) - r.point).norm() < tol);
    CHECK(out.cloud.find("t")->get(i) == doctest::Approx(r.t).epsilon(1e-12));
    CHECK(out.cloud.find("nz")->get(i) == doctest::Approx(r.direction.z()).epsilon(1e-9));
    CHECK(out.cloud.find("iterations")->get(i) == r.iterations);
    CHECK(out.cloud.find("support")->get(i) == static_cast<double>(r.support));
    CHECK(out.cloud.find("stop")->get(i) == static_cast<double>(r.stop));
  }
  const auto report = read_json(dir + "/r.json");
  CHECK(report["projection"]["queries"] == 4);
  CHECK(report["mode"] == "lsp");
  CHECK(report["params"]["min_support"] == 16);
  CHECK(report["projection"]["stop_reasons"]["converged"].get<int>() +
            report["projection"]["stop_reasons"]["max_iters"].get<int>() +
            report["projection"]["stop_reasons"]["min_support"].get<int>() ==
        4);
  CHECK(report["seconds"].contains("project"));
  CHECK(report["projection"]["evaluation"] == "fast");
  CHECK(report["projection"]["kernels"] == std::string(lsproj::kernels::kernel_isa()));
  CHECK(report["projection"]["fast_path"].contains("fallbacks"));

  // DP along -z: points move only in z.
  REQUIRE(run_cli({"project", "--cloud", dir + "/scan.ply", "--queries", dir + "/q.xyz", "-o", dir + "/d.ply",
                   "--direction", "0,0,-2", "--quiet"}) == 0);
  const auto dp = io::read_cloud(dir + "/d.ply").cloud;
  for (std::size_t i = 0; i < 4; ++i) {
    CHECK(dp.x[i] == queries.x[i]);
    CHECK(dp.y[i] == queries.y[i]);
    CHECK(dp.find("nz")->get(i) == -1.0);
  }
}

TEST_CASE(
    "thin: the noise-adaptive defaults, --fit and --fit-scales, the same bytes for any thread count and "
    "chunk size") {
  const auto dir = temp_dir("cli_fit");
  io::write_cloud(dir + "/s.ply", noisy_sphere(6000, 1.0, 0.02, 5), io::Layout{});
  const std::string in = dir + "/s.ply";
  REQUIRE(run_cli({"thin", in, "-o", dir + "/a.ply", "--threads", "1", "--report", dir + "/r.json",
                   "--quiet"}) == 0);
  REQUIRE(run_cli({"thin", in, "-o", dir + "/b.ply", "--threads", "2", "--chunk-size", "5", "--quiet"}) == 0);
  CHECK(read_bytes(dir + "/a.ply") == read_bytes(dir + "/b.ply"));
  const auto r = read_json(dir + "/r.json");
  CHECK(r["params"]["fit"] == "quadric");
  CHECK(r["params"]["noise"].get<double>() > 0.0);
  CHECK(r["params"]["min_support"].get<std::size_t>() > 16);
  CHECK(r["projection"]["fitted_surfaces"]["quadric"].get<std::size_t>() > 5000);
  // The mean keeps the fixed defaults; explicit choices win; an unknown fit is a usage error.
  REQUIRE(run_cli({"thin", in, "-o", dir + "/m.ply", "--fit", "mean", "--report", dir + "/m.json",
                   "--quiet"}) == 0);
  const auto m = read_json(dir + "/m.json");
  CHECK(m["params"]["fit"] == "mean");
  CHECK(m["params"]["min_support"] == 16);
  CHECK(m["projection"]["fitted_surfaces"]["mean"] == 6000);
  CHECK(read_bytes(dir + "/m.ply") != read_bytes(dir + "/a.ply"));
  REQUIRE(run_cli({"thin", in, "-o", dir + "/e.ply", "--min-support", "40", "--scale-factor", "3", "--report",
                   dir + "/e.json", "--quiet"}) == 0);
  const auto e = read_json(dir + "/e.json");
  CHECK(e["params"]["min_support"] == 40);
  CHECK(e["params"]["fit_core"] == 0);  // a given support is S_K's own: no grown set
  CHECK(e["params"]["h"].get<double>() == doctest::Approx(3.0 * e["params"]["spacing"].get<double>()));
  CHECK(run_cli({"thin", in, "-o", dir + "/x.ply", "--fit", "cubic", "--quiet"}) == 2);
  CHECK(!exists(dir + "/x.ply"));
  // The per-point scale: 3 by default with its measured reference; --fit-scales 1 is the one fit.
  CHECK(r["params"]["fit_scales"] == 3);
  CHECK(r["params"]["fit_residual"].get<double>() > 0.0);
  // The automatic support grows S_K past the core the per-point scale falls back to.
  CHECK(r["params"]["fit_core"].get<std::size_t>() > 0);
  CHECK(r["params"]["fit_core"].get<std::size_t>() < r["params"]["min_support"].get<std::size_t>());
  REQUIRE(run_cli({"thin", in, "-o", dir + "/one.ply", "--fit-scales", "1", "--report", dir + "/one.json",
                   "--quiet"}) == 0);
  CHECK(read_json(dir + "/one.json")["params"]["fit_scales"] == 1);
  CHECK(read_bytes(dir + "/one.ply") != read_bytes(dir + "/a.ply"));
  for (const char* bad : {"0", "9", "2.5"}) {
    CHECK(run_cli({"thin", in, "-o", dir + "/x.ply", "--fit-scales", bad, "--quiet"}) == 2);
    CHECK(!exists(dir + "/x.ply"));
  }
  // The normal weights: on at this noise (under 1.25 spacings), off with --normal-weights off.
  CHECK(r["params"]["normal_bandwidth"].get<double>() > 0.0);
  REQUIRE(run_cli({"thin", in, "-o", dir + "/nw.ply", "--normal-weights", "off", "--report", dir + "/nw.json",
                   "--quiet"}) == 0);
  CHECK(read_json(dir + "/nw.json")["params"]["normal_bandwidth"].get<double>() == 0.0);
  CHECK(read_bytes(dir + "/nw.ply") != read_bytes(dir + "/a.ply"));
  CHECK(run_cli({"thin", in, "-o", dir + "/x.ply", "--normal-weights", "maybe", "--quiet"}) == 2);
  CHECK(!exists(dir + "/x.ply"));
}

TEST_CASE("--preset paper is h = 1, eps = 1e-4, 100 passes, no min-support") {
  const auto dir = temp_dir("cli_paper");
  write_scans(dir);
  REQUIRE(run_cli({"thin", dir + "/scan.ply", "-o", dir + "/o.ply", "--preset", "paper", "--report",
                   dir + "/r.json", "--quiet"}) == 0);
  const auto r = read_json(dir + "/r.json");
  CHECK(r["params"]["h"] == 1.0);
  CHECK(r["params"]["eps"] == 1e-4);
  CHECK(r["params"]["max_iters"] == 100);
  CHECK(r["params"]["min_support"] == 0);
  CHECK(r["params"]["fit"] == "mean");
  CHECK(r["params"]["auto_scale"] == false);
  // Explicit options override the preset.
  REQUIRE(run_cli({"thin", dir + "/scan.ply", "-o", dir + "/o.ply", "--preset", "paper", "--min-support", "5",
                   "--report", dir + "/r.json", "--quiet"}) == 0);
  CHECK(read_json(dir + "/r.json")["params"]["min_support"] == 5);
}

TEST_CASE("exit codes: 2 usage, 3 bad input, 4 cannot write, a failed run leaves no file") {
  const auto dir = temp_dir("cli_exit");
  write_scans(dir);
  const std::string scan = dir + "/scan.ply";
  CHECK(run_cli({}) == 2);
  CHECK(run_cli({"frobnicate"}) == 2);
  CHECK(run_cli({"thin", scan}) == 2);                                   // no -o
  CHECK(run_cli({"thin", scan, "-o", dir + "/x.ply", "--bogus"}) == 2);  // unknown option
  CHECK(run_cli({"thin", scan, "-o", dir + "/x.ply", "--eps", "abc"}) == 2);
  CHECK(run_cli({"thin", scan, "-o", dir + "/x.ply", "--scale", "-3"}) == 2);
  CHECK(run_cli({"thin", scan, "-o", dir + "/x.ply", "--preset", "nope"}) == 2);
  CHECK(run_cli({"project", "--cloud", scan, "--queries", scan, "-o", dir + "/x.ply", "--direction",
                 "0,0,0"}) == 2);

  CHECK(run_cli({"thin", dir + "/missing.ply", "-o", dir + "/x.ply"}) == 3);
  std::ofstream(dir + "/empty.xyz") << "# nothing here\n";
  CHECK(run_cli({"thin", dir + "/empty.xyz", "-o", dir + "/x.xyz"}) == 3);
  std::ofstream(dir + "/bad.xyz") << "1 2 3\n4 5 nan\n";
  CHECK(run_cli({"thin", dir + "/bad.xyz", "-o", dir + "/x.xyz"}) == 3);

  CHECK(run_cli({"thin", scan, "-o", dir + "/no/such/dir/x.ply", "--quiet"}) == 4);
  CHECK(run_cli({"thin", scan, "-o", dir + "/x.ply", "--report", dir + "/no/such/r.json", "--quiet"}) == 4);
  CHECK(run_cli({"thin", scan, "-o", dir + "/x.unknown", "--quiet"}) == 4);
  CHECK(!exists(dir + "/x.ply"));
  CHECK(!exists(dir + "/x.xyz"));
  CHECK(list_dir(dir) ==
        std::vector<std::string>{"bad.xyz", "empty.xyz", "scan.csv", "scan.las", "scan.ply"});
  CHECK(run_cli({"info", scan}) == 0);
  CHECK(run_cli({"--help"}) == 0);
}

TEST_CASE(
    "the demo job (the README's main job, its defaults) thins the sphere at least 6x closer, as it prints") {
  const auto dir = temp_dir("cli_demo");
  const std::string said = command_output(test::lsproj_binary() + " demo -o " + dir);
  const auto r = read_json(dir + "/report.json");
  const double before = r["demo"]["mean_distance_before"].get<double>(),
               after = r["demo"]["mean_distance_after"].get<double>();
  MESSAGE(said);
  // Measured 6.34x (README): the floor leaves room for the last digits of other instruction sets.
  CHECK(before / after > 6.0);
  const auto at = said.find("x closer)");
  REQUIRE(at != std::string::npos);
  const double printed = std::stod(said.substr(said.rfind('(', at) + 1));
  CHECK(printed == doctest::Approx(before / after).epsilon(0.005));
  CHECK(said.find("20000 points") != std::string::npos);
  for (const char* file : {"/scan.ply", "/thinned.ply", "/report.json"}) CHECK(exists(dir + file));
  CHECK(io::read_cloud(dir + "/thinned.ply").cloud.size() == 20000);
}

TEST_CASE(
    "normals: adds nx ny nz, keeps every attribute, deterministic, refuses LAS output and bad options") {
  const auto dir = temp_dir("cli_normals");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", a = dir + "/a.ply", b = dir + "/b.ply";
  REQUIRE(run_cli({"normals", in, "-o", a, "--threads", "1", "--quiet", "--report", dir + "/r.json"}) == 0);
  REQUIRE(run_cli({"normals", in, "-o", b, "--threads", "2", "--chunk-size", "5", "--block-size", "3",
                   "--quiet"}) == 0);
  CHECK(read_bytes(a) == read_bytes(b));
  const auto out = io::read_cloud(a).cloud;
  const auto src = io::read_cloud(in).cloud;
  REQUIRE(out.size() == src.size());
  for (const char* name : {"red", "quality", "nx", "ny", "nz"}) CHECK(out.find(name) != nullptr);
  double min_len = 1e9;
  for (std::size_t i = 0; i < out.size(); ++i) {
    CHECK(out.x[i] == src.x[i]);
    CHECK(out.find("red")->get(i) == src.find("red")->get(i));
    const Vec3 n(out.find("nx")->get(i), out.find("ny")->get(i), out.find("nz")->get(i));
    min_len = std::min(min_len, n.norm());
  }
  CHECK(min_len > 0.999);
  const auto r = read_json(dir + "/r.json");
  CHECK(r["method"] == "fit");
  CHECK(r["normals"]["from_fit"].get<std::size_t>() > 0);
  CHECK(r["normals"]["from_fit"].get<std::size_t>() + r["normals"]["from_pca"].get<std::size_t>() +
            r["normals"]["from_projection"].get<std::size_t>() ==
        src.size());
  CHECK(run_cli({"normals", in, "-o", dir + "/n.las", "--quiet"}) == 2);
  CHECK(run_cli({"normals", in, "-o", dir + "/n.ply", "--orient", "sideways", "--quiet"}) == 2);
  CHECK(run_cli({"normals", in, "-o", dir + "/n.ply", "--method", "magic", "--quiet"}) == 2);
  CHECK(run_cli({"normals", dir + "/missing.ply", "-o", dir + "/n.ply", "--quiet"}) == 3);
  CHECK(!exists(dir + "/n.ply"));
  CHECK(!exists(dir + "/n.las"));
}

TEST_CASE("register: writes the transform atomically, a bad --init is bad input and leaves nothing") {
  const auto dir = temp_dir("cli_register");
  write_scans(dir);
  const std::string in = dir + "/scan.ply";
  REQUIRE(run_cli({"register", "--source", in, "--target", in, "-o", dir + "/t.txt", "--quiet", "--report",
                   dir + "/r.json"}) == 0);
  const Eigen::Matrix4d t = io::read_transform(dir + "/t.txt");
  // LSP pairs are surface points (the cloud thinned), so a scan onto itself lands near, not at, identity.
  CHECK((t - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() < 1e-2);
  CHECK(read_json(dir + "/r.json")["rms"].get<double>() < 0.05);
  REQUIRE(run_cli({"register", "--source", in, "--target", in, "-o", dir + "/c.txt", "--pairing", "closest",
                   "--quiet"}) == 0);
  CHECK((io::read_transform(dir + "/c.txt") - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() < 1e-12);
  test::write_bytes(dir + "/init.txt", "1 0 0\n");
  CHECK(run_cli({"register", "--source", in, "--target", in, "-o", dir + "/u.txt", "--init",
                 dir + "/init.txt", "--quiet"}) == 3);
  CHECK(run_cli({"register", "--source", in, "--target", in, "-o", dir + "/u.txt", "--pairing", "nearest",
                 "--quiet"}) == 2);
  CHECK(!exists(dir + "/u.txt"));
}

TEST_CASE(
    "curve and contour: outputs written together, bad curve and image files are bad input and leave "
    "nothing") {
  const auto dir = temp_dir("cli_curve");
  write_scans(dir);
  const std::string cloud = dir + "/scan.ply";
  test::write_bytes(dir + "/line.xyz", "0.1 0.2 0.3\n0.9 0.8 0.3\n");
  REQUIRE(run_cli({"curve", "--cloud", cloud, "--curve", dir + "/line.xyz", "-o", dir + "/c.json",
                   "--samples", "50", "--quiet"}) == 0);
  const auto doc = read_json(dir + "/c.json");
  CHECK(doc["projected"].size() == 50);
  CHECK(doc["bspline"]["degree"] == 3);
  CHECK(io::read_cloud(dir + "/c.xyz").cloud.size() == 500);
  // The projected points lie on the scan (z within its noise of the wave), the straight line did not.
  for (const auto& p : doc["projected"])
    CHECK(std::abs(p[2].get<double>() - 0.1 * std::sin(2 * M_PI * p[0].get<double>()) *
                                            std::sin(2 * M_PI * p[1].get<double>())) < 0.02);
  test::write_bytes(dir + "/bad.json", R"({"degree": 3, "knots": [0, 1], "control_points": [[0, 0, 0]]})");
  CHECK(run_cli({"curve", "--cloud", cloud, "--curve", dir + "/bad.json", "-o", dir + "/d.json",
                 "--quiet"}) == 3);
  test::write_bytes(dir + "/flat.xyz", "0.1 0.2 0.3\n0.1 0.2 0.3\n");
  CHECK(run_cli({"curve", "--cloud", cloud, "--curve", dir + "/flat.xyz", "-o", dir + "/d.json",
                 "--quiet"}) == 3);
  test::write_bytes(dir + "/one.xyz", "0.1 0.2 0.3\n");
  CHECK(run_cli({"curve", "--cloud", cloud, "--curve", dir + "/one.xyz", "-o", dir + "/d.json", "--quiet"}) ==
        3);
  CHECK(!exists(dir + "/d.json"));
  CHECK(!exists(dir + "/d.xyz"));

  std::string pgm = "P5 60 50 255\n";
  for (int y = 0; y < 50; ++y)
    for (int x = 0; x < 60; ++x)
      pgm += static_cast<char>(std::abs(std::hypot(x - 30.0, y - 25.0) - 15.0) < 3.0 ? 220 : 20);
  test::write_bytes(dir + "/ring.pgm", pgm);
  REQUIRE(run_cli({"contour", "--image", dir + "/ring.pgm", "--threshold", "128", "-o", dir + "/ring.json",
                   "--quiet", "--report", dir + "/r.json"}) == 0);
  CHECK(read_json(dir + "/ring.json")["bspline"]["closed"] == true);
  CHECK(io::read_grey_image(dir + "/ring.png").width == 60);
  CHECK(read_json(dir + "/r.json")["rounds"].get<int>() >= 1);
  test::write_bytes(dir + "/cut.pgm", pgm.substr(0, 400));
  CHECK(run_cli({"contour", "--image", dir + "/cut.pgm", "--threshold", "128", "-o", dir + "/cut.json",
                 "--quiet"}) == 3);
  CHECK(run_cli({"contour", "--image", dir + "/ring.pgm", "--threshold", "250", "-o", dir + "/cut.json",
                 "--quiet"}) == 3);
  CHECK(run_cli({"contour", "--image", dir + "/ring.pgm", "-o", dir + "/cut.json", "--quiet"}) == 2);
  CHECK(run_cli({"contour", "--image", dir + "/ring.pgm", "--threshold", "128", "--circle", "1,2", "-o",
                 dir + "/cut.json", "--quiet"}) == 2);
  CHECK(!exists(dir + "/cut.json"));
  CHECK(!exists(dir + "/cut.png"));
}

TEST_CASE(
    "each command's --help names every option its parser has, and its page in docs/commands/ holds that "
    "help") {
  CLI::App app;
  const std::vector<cli::Command> commands = {
      cli::add_info(app),     cli::add_project(app), cli::add_thin(app),     cli::add_normals(app),
      cli::add_register(app), cli::add_curve(app),   cli::add_contour(app),  cli::add_demo(app),
      cli::add_plan(app),     cli::add_merge(app),   cli::add_translate(app)};
  std::size_t options = 0;
  for (const cli::Command& c : commands) {
    const std::string name = c.app->get_name();
    CAPTURE(name);
    const std::string help = command_output(test::lsproj_binary() + " " + name + " --help");
    for (const CLI::Option* o : c.app->get_options()) {
      for (const std::string& long_name : o->get_lnames()) {
        CAPTURE(long_name);
        CHECK(help.find("--" + long_name) != std::string::npos);
        ++options;
      }
    }
    // The page's generated block (scripts/docs.py) is today's --help, whole: not a stale one.
    const std::string page = read_bytes(std::string(LSPROJ_SOURCE_DIR) + "/docs/commands/" + name + ".md");
    const std::string open = "<!-- help:" + name + " -->\n```\n";
    const auto from = page.find(open), to = page.find("\n```\n<!-- end -->", from);
    REQUIRE(from != std::string::npos);
    REQUIRE(to != std::string::npos);
    std::string expected = help;
    while (!expected.empty() && (expected.back() == '\n' || expected.back() == ' ')) expected.pop_back();
    CHECK(page.substr(from + open.size(), to - from - open.size()) == expected);
  }
  CHECK(options > 100);
}

TEST_CASE("every command has --help (exit 0), --version, options of other commands are refused") {
  CHECK(run_cli({"--help"}) == 0);
  CHECK(run_cli({"--version"}) == 0);
  for (const char* cmd :
       {"info", "project", "thin", "normals", "register", "curve", "contour", "demo", "plan", "merge"})
    CHECK_MESSAGE(run_cli({cmd, "--help"}) == 0, cmd);
  const auto dir = temp_dir("cli_help");
  write_scans(dir);
  const std::string in = dir + "/scan.ply";
  CHECK(run_cli({"info", in}) == 0);
  CHECK(run_cli({"info", "--eps", "3", in}) == 2);
  CHECK(run_cli({"info", "--orient", "none", in}) == 2);
  CHECK(run_cli({"thin", in, "-o", dir + "/x.ply", "--orient", "none"}) == 2);
  CHECK(run_cli({"thin", in, "-o", dir + "/x.ply", "--samples", "10"}) == 2);
  CHECK(run_cli({"thin", in, "--output", dir + "/x.ply", "--seed", "3"}) == 2);
  CHECK(run_cli({"demo", "--points", "100", "-o", dir + "/d", "--seed", "3", "--quiet"}) == 0);
}

TEST_CASE("without --threads the thread count comes from OMP_NUM_THREADS, then SLURM_CPUS_PER_TASK") {
  const auto dir = temp_dir("cli_threads");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", report = dir + "/r.json";
  const auto threads = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"thin", in, "-o", dir + "/x.ply", "--quiet", "--report", report};
    args.insert(args.end(), extra.begin(), extra.end());
    REQUIRE(run_cli(args) == 0);
    const auto r = read_json(report);
    return std::pair(r["threads"].get<int>(), r["threads_from"].get<std::string>());
  };
  ::unsetenv("OMP_NUM_THREADS");
  ::setenv("SLURM_CPUS_PER_TASK", "3", 1);
  CHECK(threads({}) == std::pair(3, std::string("SLURM_CPUS_PER_TASK")));
  ::setenv("OMP_NUM_THREADS", "1", 1);
  CHECK(threads({}) == std::pair(1, std::string("OMP_NUM_THREADS")));
  CHECK(threads({"--threads", "2"}) == std::pair(2, std::string("threads")));
  ::setenv("OMP_NUM_THREADS", "zero", 1);
  CHECK(threads({}).second == "SLURM_CPUS_PER_TASK");
  ::unsetenv("OMP_NUM_THREADS");
  ::unsetenv("SLURM_CPUS_PER_TASK");
  CHECK(threads({}).second == "hardware");
}

TEST_CASE("--memory: a budget below the job's estimate is refused, naming the smallest that works") {
  // --exact runs in memory only; the fast path of thin and project runs out of core instead
  // (tests/cli/test_out_of_core.cpp), so below the estimate project goes on out of core.
  const auto dir = temp_dir("cli_memory");
  write_scans(dir);
  const std::string in = dir + "/scan.ply", out = dir + "/x.ply", report = dir + "/r.json";
  const auto project = [&](const std::string& budget, std::vector<std::string> extra = {}) {
    std::vector<std::string> args{"project", "--cloud", in,         "--queries", in,
                                  "-o",      out,       "--memory", budget,      "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_cli(args);
  };
  CHECK(project("1K") == 2);
  CHECK_FALSE(exists(out));
  CHECK(project("4Q") == 2);
  CHECK(project("-3G") == 2);
  CHECK(run_cli({"thin", in, "-o", out, "--memory", "4Q", "--quiet"}) == 2);
  REQUIRE(project("1.5G", {"--report", report}) == 0);
  const auto r = read_json(report);
  CHECK(r["memory"]["budget_bytes"].get<double>() == 1.5 * (1 << 30));
  const auto estimate = r["memory"]["estimated_bytes"].get<std::size_t>();
  CHECK(estimate > r["points"].get<std::size_t>() * 100);
  CHECK(r["memory"]["peak_resident_bytes"].get<std::size_t>() > 0);
  // The smallest budget the message names is enough.
  const std::string smallest = std::to_string(estimate / (1 << 20) + 1) + "M";
  CHECK(project(smallest) == 0);
  CHECK(project(std::to_string(estimate - 1), {"--exact"}) == 2);
  REQUIRE(project(std::to_string(estimate - 1), {"--report", report}) == 0);
  CHECK(read_json(report).contains("out_of_core"));
}
