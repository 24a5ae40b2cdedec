// ICP with LSP correspondences against closest-point ICP (spec §5.5) on generated misalignments: the
// target is a noisy 20,000-point sample of the B-spline surface, the source another 5,000-point
// sample of it, moved by a rotation of 5-20 degrees about a random axis through its centre and a
// translation of 0.3 units. A run converges when the recovered motion is within 0.5 degree and 0.05
// units of the truth. Usage: register [trials=10] [json=register.json]
#include "ops/register.hpp"
#include "bspline_surface.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"

#include "perf/record.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <numbers>

using namespace lsproj;
using Clock = std::chrono::steady_clock;

namespace {

Cloud sample_surface(const perf::BSplineSurface& s, std::size_t n, double sigma, std::uint64_t seed) {
  Random rng(seed);
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = rng.uniform(), v = rng.uniform();
    const Vec3 p = s.at(u, v) + sigma * rng.normal() * s.normal(u, v);
    c.push_point(p.x(), p.y(), p.z());
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 10;
  const std::string json_path = argc > 2 ? argv[2] : "register.json";
  const perf::BSplineSurface surface;
  const double sigma = 0.02;
  const Cloud target = sample_surface(surface, 20000, sigma, 1);
  const auto prm = resolve(Params{}, estimate_spacing(target.view()));
  const SpatialIndex index = build_index(target.view(), RunOptions{});
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf(
      "target: 20000 points of the 10 x 10 B-spline surface, noise sigma %.2f; source 5000 other points; %d "
      "trials per angle\n",
      sigma, trials);
  std::printf("%6s %-14s %10s %12s %12s %8s %9s\n", "angle", "pairing", "converged", "rot err deg",
              "trans err", "iters", "seconds");
  Random rng(99);
  for (double angle : {5.0, 10.0, 15.0, 20.0}) {
    struct Tally {
      int ok = 0;
      double rot = 0, trans = 0, iters = 0, seconds = 0;
    } tally[2];
    for (int t = 0; t < trials; ++t) {
      Cloud source = sample_surface(surface, 5000, sigma, 1000 + t);
      const Vec3 axis = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
      const Vec3 shift = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized() * 0.3;
      Vec3 centre = Vec3::Zero();
      for (std::size_t i = 0; i < source.size(); ++i) centre += source.point(i);
      centre /= static_cast<double>(source.size());
      Eigen::Matrix4d moved = Eigen::Matrix4d::Identity();
      moved.topLeftCorner<3, 3>() =
          Eigen::AngleAxisd(angle * std::numbers::pi / 180, axis).toRotationMatrix();
      moved.topRightCorner<3, 1>() = centre + shift - moved.topLeftCorner<3, 3>() * centre;
      for (std::size_t i = 0; i < source.size(); ++i) {
        const Vec3 p = moved.topLeftCorner<3, 3>() * source.point(i) + moved.topRightCorner<3, 1>();
        source.x[i] = p.x(), source.y[i] = p.y(), source.z[i] = p.z();
      }
      const Eigen::Matrix4d truth = moved.inverse();
      for (int k = 0; k < 2; ++k) {
        IcpOptions o;
        o.pairing = k == 0 ? Correspondence::lsp : Correspondence::closest_point;
        const auto t0 = Clock::now();
        const IcpResult r = register_icp(source.view(), target.view(), prm, o, RunOptions{}, &index);
        const double s = std::chrono::duration<double>(Clock::now() - t0).count();
        const double rot = rotation_angle_between(r.transform, truth) * 180 / std::numbers::pi;
        const double trans = translation_between(r.transform, truth);
        auto& y = tally[k];
        y.ok += rot < 0.5 && trans < 0.05;
        y.rot += rot;
        y.trans += trans;
        y.iters += r.iterations;
        y.seconds += s;
      }
    }
    for (int k = 0; k < 2; ++k) {
      const auto& y = tally[k];
      const char* name = k == 0 ? "lsp" : "closest-point";
      std::printf("%6.0f %-14s %9.0f%% %12.3f %12.4f %8.1f %9.3f\n", angle, name, 100.0 * y.ok / trials,
                  y.rot / trials, y.trans / trials, y.iters / trials, y.seconds / trials);
      rows.push_back({{"angle_deg", angle},
                      {"pairing", name},
                      {"trials", trials},
                      {"converged_fraction", double(y.ok) / trials},
                      {"mean_rotation_error_deg", y.rot / trials},
                      {"mean_translation_error", y.trans / trials},
                      {"mean_iterations", y.iters / trials},
                      {"mean_seconds", y.seconds / trials}});
    }
  }
  perf::write_record(json_path, "register", argc, argv, rows);
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
