// Whole-cloud thinning of real shapes against the peers, in one run: each mesh sampled at N points
// with Gaussian noise of sigma = k x the mean spacing along the true normal; every method smooths
// the whole cloud; error = mean exact point-to-triangle distance (CGAL's AABB tree) / the mesh's
// bounding-box diagonal. Peers: CGAL jet_smooth_point_set, PCL MovingLeastSquares order 2.
//
// Usage: thinning_quality MESH_DIR [key=value...]
//   shapes=camel,cow,...  noise=0.25,0.5,1,2,4  points=1000000  json=thinning_quality.json
//   lsproj=default;fit=mean;m=128,sf=6   (';'-separated settings: default, or fit/m/sf/hx/sc/nw keys)
//   jet=24,48,96,192  mls=3,4.5,6,9  bilateral=48/1,96/3 (k/passes)  (empty: skip)  seed=1
//   dump=DIR  (each result's points and their errors, for perf/error_by_curvature.py)
#include "engine/auto_params.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "mesh_scan.hpp"
#include "ops/params_json.hpp"
#include "ops/thin.hpp"
#include "peer_smoothing.hpp"
#include "record.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

using namespace lsproj;
using Clock = std::chrono::steady_clock;
using K = CGAL::Simple_cartesian<double>;

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, sep);)
    if (!item.empty()) out.push_back(item);
  return out;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Error {
  double mean = 0.0, median = 0.0, top1_share = 0.0;
};

// Exact distances to the true surface.
class Scorer {
 public:
  explicit Scorer(const perf::Mesh& m) : diagonal_(m.diagonal()) {
    for (const auto& t : m.triangles) {
      const auto p = [&](int i) {
        const Vec3& v = m.vertices[t[i]];
        return K::Point_3(v.x(), v.y(), v.z());
      };
      triangles_.emplace_back(p(0), p(1), p(2));
    }
    tree_.insert(triangles_.begin(), triangles_.end());
    tree_.accelerate_distance_queries();
  }
  // Distances of the points to the mesh over its diagonal, in the points' order.
  std::vector<double> distances(const std::vector<Vec3>& pts) const {
    std::vector<double> d(pts.size());
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, pts.size()), [&](const tbb::blocked_range<std::size_t>& r) {
          for (std::size_t i = r.begin(); i < r.end(); ++i)
            d[i] =
                std::sqrt(tree_.squared_distance(K::Point_3(pts[i].x(), pts[i].y(), pts[i].z()))) / diagonal_;
        });
    return d;
  }

 private:
  using Tree = CGAL::AABB_tree<
      CGAL::AABB_traits<K, CGAL::AABB_triangle_primitive<K, std::vector<K::Triangle_3>::const_iterator>>>;
  double diagonal_;
  std::vector<K::Triangle_3> triangles_;
  Tree tree_;
};

// The distances' mean (the score), median, and the share of the total that the farthest 1 % of the
// points hold (where the error comes from).
Error error_of(std::vector<double> d) {
  Error e;
  if (d.empty()) return e;
  double sum = 0.0;
  for (const double v : d) sum += v;  // in order: the same bits for any thread count
  e.mean = sum / static_cast<double>(d.size());
  const auto top =
      d.begin() + static_cast<std::ptrdiff_t>(d.size() - std::max<std::size_t>(1, d.size() / 100));
  std::nth_element(d.begin(), top, d.end());
  double top_sum = 0.0;
  for (auto it = top; it != d.end(); ++it) top_sum += *it;
  e.top1_share = sum > 0.0 ? top_sum / sum : 0.0;
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, top);
  e.median = *mid;
  return e;
}

// The points and their distances as raw little-endian doubles: n distances, then n x, y, z.
void dump_points(const std::string& path, const std::vector<Vec3>& pts, const std::vector<double>& d) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size() * sizeof(double)));
  for (const Vec3& p : pts) f.write(reinterpret_cast<const char*>(p.data()), 3 * sizeof(double));
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::vector<Vec3> points_of(const Cloud& c) {
  std::vector<Vec3> pts(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) pts[i] = c.point(i);
  return pts;
}

struct Result {
  std::string method, setting;
  double seconds = 0;
  std::vector<Vec3> points;  // the smoothed cloud, scored after
  Error error;
  nlohmann::ordered_json extra = nlohmann::ordered_json::object();
};

// The index's normals at `radius` replaced by the points' true ones (`normals`, in the cloud's
// order): the normal weights with perfect normals, a bound for any estimate of them. The index
// keeps the normals it computed in storage of its own, which the probe overwrites in place.
void use_true_normals(const SpatialIndex& index, double radius, const std::vector<Vec3>& normals) {
  const PointNormals cached = index.point_normals(radius);
  float* columns[3] = {const_cast<float*>(cached.x.data()), const_cast<float*>(cached.y.data()),
                       const_cast<float*>(cached.z.data())};
  const std::span<const std::uint32_t> order = index.order();
  for (std::size_t k = 0; k < order.size(); ++k)
    for (int a = 0; a < 3; ++a) columns[a][k] = static_cast<float>(normals[order[k]][a]);
}

// One lsproj setting: "default" (the library's defaults) or keys fit=, m= (min-support), sf= (h
// as a multiple of the spacing estimate), hx= (the automatic h times this), sc= (the fit's scales),
// nw=0 (no normal weights); fw= (the fit's h times this), msx= (the min-support times this, to a
// multiple of 16), core= (the set's core times this, likewise; 0: none), nrx= (the normal weights'
// radius times this), nb= (their bandwidth in degrees): these six set after the reference residual
// was measured with the defaults, for exploring. bias=1 thins `clean` (the same points without
// their noise) with the parameters resolved on the noisy cloud: the error the fit's bias alone leaves.
// tn=1 weighs by the points' true normals (`mesh_normals`) where the normal weights are on (the noisy
// cloud's index: not with bias=1).
Result run_lsproj(const Cloud& noisy, const Cloud& clean, const std::vector<Vec3>& mesh_normals,
                  const std::string& setting) {
  Params p;
  double h_times = 1.0, normal_radius_times = 1.0, normal_bandwidth = 0.0;
  double fit_h_times = 1.0, min_support_times = 1.0, core_times = 1.0;
  bool bias_only = false, true_normals = false;
  for (const auto& kv : split(setting, ',')) {
    const auto eq = kv.find('=');
    if (kv == "default") continue;
    const std::string key = kv.substr(0, eq), value = eq == std::string::npos ? "" : kv.substr(eq + 1);
    if (key == "fit")
      p.fit = *parse_fit(value);
    else if (key == "m")
      p.min_support = std::stoul(value);
    else if (key == "sf")
      p.scale_factor = std::stod(value);
    else if (key == "sc")
      p.fit_scales = std::stoi(value);
    else if (key == "hx")
      h_times = std::stod(value);
    else if (key == "nw")
      p.normal_weights = value != "0";
    else if (key == "nrx")
      normal_radius_times = std::stod(value);
    else if (key == "nb")
      normal_bandwidth = std::stod(value);
    else if (key == "fw")
      fit_h_times = std::stod(value);
    else if (key == "msx")
      min_support_times = std::stod(value);
    else if (key == "core")
      core_times = std::stod(value);
    else if (key == "bias")
      bias_only = value != "0";
    else if (key == "tn")
      true_normals = value != "0";
    else
      throw std::runtime_error("unknown lsproj key " + key);
  }
  Cloud c = noisy;
  const auto t0 = Clock::now();
  RunOptions options;
  const SpatialIndex index = build_index(c.view(), options);
  EngineParams prm = resolve(p, c.view(), index, options);
  prm.h *= h_times;
  prm.tuning.fit_h *= fit_h_times;
  const auto times_to_16 = [](std::size_t n, double times) {
    return static_cast<std::size_t>(16.0 * std::round(static_cast<double>(n) * times / 16.0));
  };
  prm.min_support = times_to_16(prm.min_support, min_support_times);
  prm.tuning.fit_core = times_to_16(prm.tuning.fit_core, core_times);
  prm.tuning.normal_radius *= normal_radius_times;  // after the reference residual: for exploring only
  if (normal_bandwidth > 0.0 && prm.tuning.normal_bandwidth > 0.0)
    prm.tuning.normal_bandwidth = normal_bandwidth;
  if (true_normals && prm.tuning.normal_bandwidth > 0.0)
    use_true_normals(index, prm.tuning.normal_radius, mesh_normals);
  FastCounters counters;
  const RunStats stats = [&] {
    if (!bias_only) return thin_in_place(c, prm, options, &index, &counters);
    c = clean;
    const SpatialIndex clean_index = build_index(c.view(), options);
    return thin_in_place(c, prm, options, &clean_index, &counters);
  }();
  Result r{"lsproj", setting, seconds_since(t0), points_of(c)};
  r.extra = {
      {"params", to_json(prm)},
      {"quadric_share", static_cast<double>(stats.surfaces[2]) / static_cast<double>(stats.count())},
      {"fallbacks", counters.fallbacks + counters.direct_by_cost},
      {"leaves_weighed_per_query",
       static_cast<double>(counters.leaves_weighed) / static_cast<double>(c.size())},
      {"nodes_bounded_per_query",
       static_cast<double>(counters.nodes_bounded) / static_cast<double>(c.size())},
      {"rounds_per_query", static_cast<double>(counters.refinement_rounds) / static_cast<double>(c.size())},
      {"mean_iterations", static_cast<double>(stats.iterations_total) / static_cast<double>(stats.count())},
      {"mean_support", static_cast<double>(stats.support_total) / static_cast<double>(stats.count())}};
  return r;
}

Result run_jet(const Cloud& noisy, unsigned k) {
  perf::Smoothed s = perf::cgal_jet_smooth(noisy, k);
  return {"CGAL jet_smooth_point_set", "k=" + std::to_string(k), s.seconds, std::move(s.points)};
}

// setting "K/P": k neighbours, P passes.
Result run_bilateral(const Cloud& noisy, const std::string& setting) {
  const auto slash = setting.find('/');
  const unsigned k = static_cast<unsigned>(std::stoul(setting.substr(0, slash)));
  const unsigned passes =
      slash == std::string::npos ? 1 : static_cast<unsigned>(std::stoul(setting.substr(slash + 1)));
  perf::Smoothed s = perf::cgal_bilateral_smooth(noisy, k, passes);
  return {"CGAL bilateral_smooth_point_set", "k=" + std::to_string(k) + "/" + std::to_string(passes),
          s.seconds, std::move(s.points)};
}

#if LSPROJ_HAVE_PCL
Result run_mls(const Cloud& noisy, double radius_spacings, double spacing) {
  perf::Smoothed s = perf::pcl_mls_smooth(noisy, radius_spacings * spacing);
  char name[32];
  std::snprintf(name, sizeof name, "r=%g", radius_spacings);
  const std::size_t points_out = s.points.size();
  Result r{"PCL MovingLeastSquares order 2", name, s.seconds, std::move(s.points)};
  r.extra = {{"points_out", points_out}};
  return r;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: thinning_quality MESH_DIR [shapes=...] [noise=...] [points=N] [lsproj=...] "
                 "[jet=...] [mls=...] [bilateral=K/P,...] [json=...] [dump=DIR]\n");
    return 2;
  }
  std::map<std::string, std::string> opt{
      {"shapes", "camel,cow,dino,homer,lion-head,fandisk,bull,triceratops"},
      {"noise", "0.25,0.5,1,2,4"},
      {"points", "1000000"},
      {"lsproj", "default;fit=mean"},
      {"jet", "24,48,96,192"},
      {"mls", "3,4.5,6,9"},
      {"bilateral", ""},
      {"json", "thinning_quality.json"},
      {"seed", "1"},
      {"dump", ""}};
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    const auto eq = a.find('=');
    if (eq == std::string::npos || !opt.count(a.substr(0, eq))) {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
    opt[a.substr(0, eq)] = a.substr(eq + 1);
  }
  const std::size_t n = std::stoul(opt["points"]);
  const bool bias_wanted = opt["lsproj"].find("bias=") != std::string::npos;
  const bool true_normals_wanted = opt["lsproj"].find("tn=") != std::string::npos;
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  nlohmann::ordered_json doc = perf::record_head("thinning_quality", argc, argv);
  doc["points"] = n;
  const auto write = [&] {
    doc["rows"] = rows;
    std::ofstream(opt["json"]) << doc.dump(1) << "\n";
  };
  std::printf("%-12s %5s %-32s %-22s %9s %11s %10s %10s %6s\n", "shape", "noise", "method", "setting",
              "seconds", "points/s", "error", "median", "top1%");
  for (const auto& shape : split(opt["shapes"], ',')) {
    const perf::Mesh mesh =
        perf::read_off(opt["shapes"].empty() ? "" : std::string(argv[1]) + "/" + shape + ".off");
    const Scorer scorer(mesh);
    const double spacing = perf::mean_spacing(mesh, n);
    for (const auto& level : split(opt["noise"], ',')) {
      const double k = std::stod(level);
      std::vector<Vec3> true_normals;  // only where a setting weighs by them
      const Cloud noisy = perf::sample_mesh(mesh, n, k * spacing, std::stoull(opt["seed"]), true,
                                            true_normals_wanted ? &true_normals : nullptr);
      const Cloud clean =  // only where a setting thins the points without their noise
          bias_wanted ? perf::sample_mesh(mesh, n, k * spacing, std::stoull(opt["seed"]), false) : Cloud{};
      std::vector<Result> results;
      // Scored as they come, so that only one smoothed cloud is held at a time.
      const auto add = [&](Result r) {
        const std::vector<double> d = scorer.distances(r.points);
        r.error = error_of(d);
        if (!opt["dump"].empty()) {
          const std::string path =
              opt["dump"] + "/" + shape + "-noise" + level + "-" + std::to_string(results.size()) + ".bin";
          dump_points(path, r.points, d);
          r.extra["dump"] = path;
        }
        r.points = {};
        results.push_back(std::move(r));
      };
      add({"input", "", 0.0, points_of(noisy)});
      for (const auto& s : split(opt["lsproj"], ';')) add(run_lsproj(noisy, clean, true_normals, s));
      for (const auto& s : split(opt["jet"], ',')) add(run_jet(noisy, static_cast<unsigned>(std::stoul(s))));
      for (const auto& s : split(opt["bilateral"], ',')) add(run_bilateral(noisy, s));
#if LSPROJ_HAVE_PCL
      for (const auto& s : split(opt["mls"], ',')) add(run_mls(noisy, std::stod(s), spacing));
#endif
      for (const auto& r : results) {
        const double pps = r.seconds > 0 ? static_cast<double>(n) / r.seconds : 0.0;
        std::printf("%-12s %5s %-32s %-22s %9.2f %11.0f %10.3e %10.3e %6.3f\n", shape.c_str(), level.c_str(),
                    r.method.c_str(), r.setting.c_str(), r.seconds, pps, r.error.mean, r.error.median,
                    r.error.top1_share);
        rows.push_back({{"shape", shape},
                        {"noise_spacings", k},
                        {"method", r.method},
                        {"setting", r.setting},
                        {"seconds", r.seconds},
                        {"points_per_second", pps},
                        {"error", r.error.mean},
                        {"error_median", r.error.median},
                        {"error_top1_share", r.error.top1_share},
                        {"extra", r.extra}});
      }
      std::fflush(stdout);
      write();
    }
  }
  std::printf("written: %s\n", opt["json"].c_str());
  return 0;
}
