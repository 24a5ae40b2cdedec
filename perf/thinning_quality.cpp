// Whole-cloud thinning of real shapes against the peers, in one run: each mesh sampled at N points
// with Gaussian noise of sigma = k x the mean spacing along the true normal; every method smooths
// the whole cloud; error = mean exact point-to-triangle distance (CGAL's AABB tree) / the mesh's
// bounding-box diagonal. Peers: CGAL jet_smooth_point_set and bilateral_smooth_point_set, PCL
// MovingLeastSquares order 2, MeshLab's APSS and RIMLS projections (perf/meshlab_smoothing.hpp).
//
// Usage: thinning_quality MESH_DIR [key=value...]
//   shapes=camel,cow,...  noise=0.25,0.5,1,2,4  points=1000000  json=thinning_quality.json
//   lsproj=default;fit=mean;m=128,sf=6   (';'-separated settings: default, or fit/m/sf/hx/sc/nw keys)
//   jet=24,48,96,192  mls=3,4.5,6,9  bilateral=48/1,96/3 (k/passes)  apss=4,6,8  rimls=4,6,8
//   (MeshLab's filter scale)  sphere=4,6,8 (perf/sphere_probe.hpp's h in spacings; sphere_steps=15,
//   sphere_normals=pca or true: PCA normals oriented locally or by the true normals)
//   (empty: skip)  seed=1
//   grow=N  (up to N more settings a method and cell: while the best setting lies at its grid's
//   edge along one of its numbers, the next one beyond it is run, so that the best is inside)
//   dump=DIR  (each result's points and their errors, for perf/error_by_curvature.py)
#include "engine/auto_params.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "mesh_scan.hpp"
#include "meshlab_smoothing.hpp"
#include "ops/params_json.hpp"
#include "ops/thin.hpp"
#include "peer_smoothing.hpp"
#include "record.hpp"
#include "sphere_probe.hpp"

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
#include <functional>
#include <map>
#include <optional>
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
  cached.ensure_all();  // computed first, so that none is computed over the true ones later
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
// cloud's index: not with bias=1). refx=F sets the per-point scale's residual reference to F times the
// true noise variance (`sigma` squared); iter=N projects the moved points again, N - 1 times.
Result run_lsproj(const Cloud& noisy, const Cloud& clean, const std::vector<Vec3>& mesh_normals,
                  const std::string& setting, double sigma) {
  Params p;
  double h_times = 1.0, normal_radius_times = 1.0, normal_bandwidth = 0.0;
  double fit_h_times = 1.0, min_support_times = 1.0, core_times = 1.0;
  bool bias_only = false, true_normals = false;
  int iterations = 1;
  double reference_times_sigma2 = 0.0;  // refx=F: the fit's residual reference F x the true sigma^2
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
    else if (key == "iter")
      iterations = std::stoi(value);
    else if (key == "refx")
      reference_times_sigma2 = std::stod(value);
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
  if (reference_times_sigma2 > 0.0) prm.tuning.fit_residual = reference_times_sigma2 * sigma * sigma;
  if (true_normals && prm.tuning.normal_bandwidth > 0.0)
    use_true_normals(index, prm.tuning.normal_radius, mesh_normals);
  FastCounters counters;
  const RunStats stats = [&] {
    if (!bias_only) return thin_in_place(c, prm, options, &index, &counters);
    c = clean;
    const SpatialIndex clean_index = build_index(c.view(), options);
    return thin_in_place(c, prm, options, &clean_index, &counters);
  }();
  // iter=N: the moved points projected again onto the noisy cloud, N - 1 times (an MLS-style
  // projection whose weights centre on the last point instead of the noisy one).
  for (int it = 1; it < iterations; ++it) {
    const std::vector<Projection> again =
        project_queries(noisy.view(), c.view(), prm, std::nullopt, options, &index, &counters);
    for (std::size_t i = 0; i < c.size(); ++i) {
      c.x[i] = again[i].point.x();
      c.y[i] = again[i].point.y();
      c.z[i] = again[i].point.z();
    }
  }
  Result r{"lsproj", setting, seconds_since(t0), points_of(c)};
  r.extra = {
      {"params", to_json(prm)},
      {"reference_over_sigma2", prm.tuning.fit_residual / (sigma * sigma)},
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

// A peer method's grid in one cell: its settings are tuples of numbers ("k=48/3": k 48, 3 passes),
// each run and scored as it is added.
struct PeerGrid {
  std::string method;
  std::vector<std::string> names;  // the numbers', the first names the setting: "k", "r", "s"
  std::vector<double> floor;       // the smallest meaningful value of each number
  std::vector<bool> additive;      // grown by steps (passes), not by ratios
  std::vector<bool> integral;
  std::function<perf::Smoothed(const std::vector<double>&)> smooth;
  std::vector<std::vector<double>> done;
  std::vector<double> errors;
};

std::string setting_name(const PeerGrid& g, const std::vector<double>& v) {
  std::string s = g.names[0] + "=";
  for (std::size_t d = 0; d < v.size(); ++d) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%s%g", d ? "/" : "", v[d]);
    s += buf;
  }
  return s;
}

std::vector<double> parse_setting(const std::string& text, std::size_t dims) {
  std::vector<double> v;
  for (const auto& part : split(text, '/')) v.push_back(std::stod(part));
  if (v.size() == 1 && dims == 2) v.push_back(1.0);  // bilateral "k": one pass
  if (v.size() != dims)
    throw std::runtime_error("setting " + text + " needs " + std::to_string(dims) + " numbers");
  return v;
}

// The setting beyond the best one along a number where the best lies at the grid's edge (no
// setting on both sides of it there, the others equal), stepped as the grid's two last values
// along that line are (or doubled, halved); none where every number is inside or at its floor.
std::optional<std::vector<double>> next_setting(const PeerGrid& g) {
  const std::size_t best =
      static_cast<std::size_t>(std::min_element(g.errors.begin(), g.errors.end()) - g.errors.begin());
  const std::vector<double>& b = g.done[best];
  for (std::size_t d = 0; d < b.size(); ++d) {
    std::vector<double> line;
    for (const auto& v : g.done) {
      bool same = true;
      for (std::size_t e = 0; e < b.size(); ++e) same = same && (e == d || v[e] == b[e]);
      if (same) line.push_back(v[d]);
    }
    std::sort(line.begin(), line.end());
    const bool up = b[d] == line.back(), down = b[d] == line.front();
    if (!up && !down) continue;
    double next;
    if (up) {
      const double prev = line.size() > 1 ? line[line.size() - 2] : (g.additive[d] ? b[d] - 2 : b[d] / 2);
      next = g.additive[d] ? b[d] + (b[d] - prev) : b[d] * (b[d] / prev);
    } else {
      const double after = line.size() > 1 ? line[1] : (g.additive[d] ? b[d] + 2 : b[d] * 2);
      next = g.additive[d] ? b[d] - (after - b[d]) : b[d] / (after / b[d]);
      next = std::max(next, g.floor[d]);
    }
    if (g.integral[d]) next = std::round(next);
    if (next == b[d]) continue;  // at its floor
    std::vector<double> v = b;
    v[d] = next;
    if (std::find(g.done.begin(), g.done.end(), v) == g.done.end()) return v;
  }
  return std::nullopt;
}

PeerGrid jet_grid(const Cloud& noisy) {
  return {"CGAL jet_smooth_point_set", {"k"}, {6}, {false}, {true}, [&noisy](const std::vector<double>& v) {
            return perf::cgal_jet_smooth(noisy, static_cast<unsigned>(v[0]));
          }};
}

// Settings "K/P": k neighbours, P passes.
PeerGrid bilateral_grid(const Cloud& noisy) {
  return {"CGAL bilateral_smooth_point_set",
          {"k", "passes"},
          {6, 1},
          {false, true},
          {true, true},
          [&noisy](const std::vector<double>& v) {
            return perf::cgal_bilateral_smooth(noisy, static_cast<unsigned>(v[0]),
                                               static_cast<unsigned>(v[1]));
          }};
}

#if LSPROJ_HAVE_PCL
// The radius in spacings of the cell's sampling.
PeerGrid mls_grid(const Cloud& noisy, double spacing) {
  return {"PCL MovingLeastSquares order 2",
          {"r"},
          {1.5},
          {false},
          {false},
          [&noisy, spacing](const std::vector<double>& v) {
            return perf::pcl_mls_smooth(noisy, v[0] * spacing);
          }};
}
#endif

// The probe of perf/sphere_probe.hpp at h spacings.
PeerGrid sphere_grid(const Cloud& noisy, double spacing, int steps, const std::vector<Vec3>* orient) {
  return {orient ? "probe: algebraic sphere, normals oriented by the true ones" : "probe: algebraic sphere",
          {"h"},
          {1.0},
          {false},
          {false},
          [&noisy, spacing, steps, orient](const std::vector<double>& v) {
            return perf::sphere_probe_smooth(noisy, v[0] * spacing, steps, orient);
          }};
}

PeerGrid meshlab_grid(const Cloud& noisy, perf::MeshlabMls variant) {
  return {
      variant == perf::MeshlabMls::apss ? "MeshLab MLS projection (APSS)" : "MeshLab MLS projection (RIMLS)",
      {"s"},
      {1.0},
      {false},
      {false},
      [&noisy, variant](const std::vector<double>& v) {
        return perf::meshlab_mls_smooth(noisy, variant, v[0]);
      }};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(
        stderr,
        "usage: thinning_quality MESH_DIR [shapes=...] [noise=...] [points=N] [lsproj=...] "
        "[jet=...] [mls=...] [bilateral=K/P,...] [apss=...] [rimls=...] [grow=N] [json=...] [dump=DIR]\n");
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
      {"apss", ""},
      {"rimls", ""},
      {"grow", "0"},
      {"sphere", ""},
      {"sphere_steps", "15"},
      {"sphere_normals", "pca"},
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
  const int grow = std::stoi(opt["grow"]);
  const bool meshlab = !(opt["apss"].empty() && opt["rimls"].empty());
  if (meshlab && !perf::meshlab_available()) {
    std::fprintf(stderr, "apss= and rimls= need meshlabserver and xvfb-run (apt-get install meshlab xvfb)\n");
    return 2;
  }
  const bool bias_wanted = opt["lsproj"].find("bias=") != std::string::npos;
  const bool true_normals_wanted =
      opt["lsproj"].find("tn=") != std::string::npos || opt["sphere_normals"] == "true";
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
      for (const auto& s : split(opt["lsproj"], ';'))
        add(run_lsproj(noisy, clean, true_normals, s, k * spacing));
      std::vector<std::pair<std::string, PeerGrid>> grids;
      grids.emplace_back("jet", jet_grid(noisy));
      grids.emplace_back("bilateral", bilateral_grid(noisy));
#if LSPROJ_HAVE_PCL
      grids.emplace_back("mls", mls_grid(noisy, spacing));
#endif
      grids.emplace_back("sphere", sphere_grid(noisy, spacing, std::stoi(opt["sphere_steps"]),
                                               opt["sphere_normals"] == "true" ? &true_normals : nullptr));
      if (meshlab) {
        grids.emplace_back("apss", meshlab_grid(noisy, perf::MeshlabMls::apss));
        grids.emplace_back("rimls", meshlab_grid(noisy, perf::MeshlabMls::rimls));
      }
      for (auto& [key, grid] : grids) {
        const auto run = [&, &grid = grid](const std::vector<double>& v, bool grown) {
          perf::Smoothed smoothed = grid.smooth(v);
          Result r{grid.method, setting_name(grid, v), smoothed.seconds, std::move(smoothed.points)};
          if (grown) r.extra["grown"] = true;
          add(std::move(r));
          grid.done.push_back(v);
          grid.errors.push_back(results.back().error.mean);
        };
        for (const auto& text : split(opt[key], ',')) run(parse_setting(text, grid.names.size()), false);
        for (int step = 0; !grid.done.empty() && step < grow; ++step) {
          const auto next = next_setting(grid);
          if (!next) break;
          run(*next, true);
        }
      }
      for (const auto& r : results) {
        const double pps = r.seconds > 0 ? static_cast<double>(n) / r.seconds : 0.0;
        std::printf("%-12s %5s %-32s %-22s %9.2f %11.0f %10.3e %10.3e %6.3f\n", shape.c_str(), level.c_str(),
                    r.method.c_str(), r.setting.c_str(), r.seconds, pps, r.error.mean, r.error.median,
                    r.error.top1_share);
        rows.push_back({{"shape", shape},
                        {"points", n},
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
