// Normal estimation (spec §5.2) on generated shapes that know their true normals: a sphere, a torus
// and the bicubic B-spline surface, at several noise levels (sigma = level x point spacing along the
// normal). Columns: mean angle error of the unoriented line (degrees), the fraction oriented like the
// truth (outwards; upwards for the open surface), points/s. Methods: the fitted surface's normal
// (lsproj's default), lsproj's self-projection direction (PCA where p* = p), lsproj's PCA of the
// final working set, plain PCA on k nearest neighbours (Hoppe et al.; k = 10, 20, 30, 50) and, built
// with -DLSPROJ_WITH_PCL=ON, PCL's NormalEstimationOMP on the same k, all oriented by the same MST
// propagation.
// Usage: normals [points=100000] [json=normals.json]
#include "ops/normals.hpp"
#include "bspline_surface.hpp"
#include "engine/auto_params.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "record.hpp"

#include <nlohmann/json.hpp>

#if LSPROJ_HAVE_PCL
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#endif

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numbers>
#include <string>

using namespace lsproj;
using Clock = std::chrono::steady_clock;

namespace {

struct Shape {
  Cloud cloud;
  std::vector<Vec3> truth;  // unit true normal of each point (outwards / upwards)
};

// A sampler returns a point on the shape and its true normal from two uniform numbers.
using Sampler = std::function<void(Random&, Vec3&, Vec3&)>;

Shape sample(const Sampler& at, std::size_t n, double sigma, std::uint64_t seed) {
  Random rng(seed);
  Shape s;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 p, nrm;
    at(rng, p, nrm);
    p += sigma * rng.normal() * nrm;
    s.cloud.push_point(p.x(), p.y(), p.z());
    s.truth.push_back(nrm);
  }
  return s;
}

void on_sphere(Random& rng, Vec3& p, Vec3& n) {
  n = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
  p = n;
}

void on_torus(Random& rng, Vec3& p, Vec3& n) {  // R = 1, r = 0.4, uniform by area (rejection)
  const double R = 1.0, r = 0.4;
  double phi;
  do phi = rng.uniform(0, 2 * std::numbers::pi);
  while (rng.uniform() * (R + r) > R + r * std::cos(phi));
  const double theta = rng.uniform(0, 2 * std::numbers::pi);
  n = Vec3(std::cos(phi) * std::cos(theta), std::cos(phi) * std::sin(theta), std::sin(phi));
  p = Vec3((R + r * std::cos(phi)) * std::cos(theta), (R + r * std::cos(phi)) * std::sin(theta),
           r * std::sin(phi));
}

#if LSPROJ_HAVE_PCL
std::vector<Vec3> pcl_normals(const Cloud& c, std::size_t k) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::size_t i = 0; i < c.size(); ++i)
    in->push_back(
        pcl::PointXYZ(static_cast<float>(c.x[i]), static_cast<float>(c.y[i]), static_cast<float>(c.z[i])));
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(in);
  ne.setKSearch(static_cast<int>(k) + 1);  // PCL's neighbourhood includes the point itself
  pcl::PointCloud<pcl::Normal> out;
  ne.compute(out);
  std::vector<Vec3> n;
  for (const auto& p : out) n.emplace_back(p.normal_x, p.normal_y, p.normal_z);
  return n;
}
#endif

struct Score {
  double angle_deg = 0, oriented = 0, points_per_second = 0;
};

Score score(const Shape& s, const std::vector<Vec3>& normals, double seconds) {
  Score r;
  for (std::size_t i = 0; i < normals.size(); ++i) {
    const double c = normals[i].dot(s.truth[i]);
    r.angle_deg += std::acos(std::min(1.0, std::abs(c))) * 180.0 / std::numbers::pi;
    r.oriented += c > 0;
  }
  r.angle_deg /= static_cast<double>(normals.size());
  r.oriented /= static_cast<double>(normals.size());
  r.points_per_second = static_cast<double>(normals.size()) / seconds;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 100000;
  const std::string json_path = argc > 2 ? argv[2] : "normals.json";
  const perf::BSplineSurface surface;
  const std::vector<std::pair<std::string, Sampler>> shapes = {
      {"sphere", on_sphere}, {"torus", on_torus}, {"bspline", [&](Random& rng, Vec3& p, Vec3& nrm) {
                                                     const double u = rng.uniform(), v = rng.uniform();
                                                     p = surface.at(u, v);
                                                     nrm = surface.normal(u, v);
                                                   }}};
  RunOptions run;
  const std::size_t k = 10;                       // the orientation graph's k
  const std::size_t kPeerK[] = {10, 20, 30, 50};  // PCL's and Open3D's usual choices
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("%zu points per shape, noise sigma = level x spacing along the normal, k = %zu, all threads\n",
              n, k);
  std::printf("%-8s %6s %-28s %10s %9s %12s\n", "shape", "noise", "method", "angle deg", "oriented",
              "points/s");
  for (const auto& [name, at] : shapes) {
    const double spacing = estimate_spacing(sample(at, n, 0.0, 1).cloud.view());
    for (double level : {0.0, 0.25, 0.5, 1.0, 2.0}) {
      const Shape s = sample(at, n, level * spacing, 7);
      std::vector<std::string> methods = {"lsp-fit (default)", "lsp-projection", "lsp-working-set-pca"};
      for (const std::size_t kk : kPeerK) methods.push_back("pca-knn k=" + std::to_string(kk));
#if LSPROJ_HAVE_PCL
      for (const std::size_t kk : kPeerK) methods.push_back("pcl-normal-estimation k=" + std::to_string(kk));
#endif
      EngineParams prm;
      for (const std::string& method : methods) {
        const auto t0 = Clock::now();
        std::vector<Vec3> normals;
        const auto kpos = method.find("k=");
        const std::size_t kk = kpos == std::string::npos ? k : std::stoul(method.substr(kpos + 2));
        if (method.rfind("pca-knn", 0) == 0) {
          const Neighbours g = nearest_neighbours(s.cloud.view(), kk, run);
          normals = pca_normals(s.cloud.view(), g, run);
          orient_mst(s.cloud.view(), g, normals);
#if LSPROJ_HAVE_PCL
        } else if (method.rfind("pcl-normal-estimation", 0) == 0) {
          normals = pcl_normals(s.cloud, kk);
          orient_mst(s.cloud.view(), nearest_neighbours(s.cloud.view(), k, run), normals);
#endif
        } else {  // the library's defaults, resolved from the cloud (index and noise estimate timed)
          const SpatialIndex index = build_index(s.cloud.view(), run);
          prm = resolve(Params{}, s.cloud.view(), index, run);
          NormalOptions o;
          o.neighbours = k;
          o.method = method == "lsp-projection"        ? NormalMethod::projection
                     : method == "lsp-working-set-pca" ? NormalMethod::pca
                                                       : NormalMethod::fit;
          normals = estimate_normals(s.cloud.view(), prm, o, run, &index);
        }
        const Score r = score(s, normals, std::chrono::duration<double>(Clock::now() - t0).count());
        std::printf("%-8s %6.2f %-28s %10.3f %9.4f %12.0f\n", name.c_str(), level, method.c_str(),
                    r.angle_deg, r.oriented, r.points_per_second);
        std::fflush(stdout);
        rows.push_back({{"shape", name},
                        {"points", n},
                        {"noise_over_spacing", level},
                        {"method", method},
                        {"mean_angle_error_deg", r.angle_deg},
                        {"oriented_fraction", r.oriented},
                        {"points_per_second", r.points_per_second},
                        {"h", prm.h}});
      }
    }
  }
  nlohmann::ordered_json record = perf::record_head("normals", argc, argv);
  record["rows"] = rows;
  std::ofstream(json_path) << record.dump(1) << "\n";
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
