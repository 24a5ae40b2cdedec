// The paper's figures, reproduced as PNG pictures with their numbers printed (and written as JSON):
//   fig3  relative error against noise thickness rho in [0, 0.01], N = 60,000 (B-spline surface)
//   fig4  thinning 1000 noisy points of a closed 2-D B-spline curve
//   fig5  thinning 1000 noisy points of a 3-D helix
//   fig7  oriented normals of a noisy torus
//   fig8  two curves projected onto a cylinder of 12,516 points
//   fig10 the contour of a CT-like image
//   fig11 MLS (local quadratic fit) against LSP thinning of a dense 2-D set of 1,511 points
//   register  LSP-ICP: a part of the B-spline surface moved by 15 degrees, before and after
// Usage: figures FIGURE|all [out_dir=.]   (one command per picture)
#include "bspline_surface.hpp"
#include "engine/spacing.hpp"
#include "io/image.hpp"
#include "ops/contour.hpp"
#include "ops/curve.hpp"
#include "ops/normals.hpp"
#include "ops/register.hpp"
#include "ops/synthetic.hpp"
#include "ops/thin.hpp"
#include "perf/record.hpp"

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <string>

using namespace lsproj;
using json = nlohmann::ordered_json;

namespace {

constexpr io::Rgb kGrey{170, 170, 170}, kRed{220, 30, 30}, kBlue{40, 90, 230}, kBlack{0, 0, 0},
    kGreen{20, 150, 60};

// Maps a view of 3-D points (orthographic, turned by azimuth and elevation) into a picture's
// pixels, fitted to the bounds of the points it was made from.
class View {
 public:
  View(const std::vector<Vec3>& fit, int width, int height, double azimuth_deg = 0,
       double elevation_deg = 90) {
    const double a = azimuth_deg * std::numbers::pi / 180, e = elevation_deg * std::numbers::pi / 180;
    right_ = Vec3(std::cos(a), std::sin(a), 0);
    up_ = Vec3(-std::sin(a) * std::sin(e), std::cos(a) * std::sin(e), std::cos(e));
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& p : fit) {
      x0 = std::min(x0, p.dot(right_)), x1 = std::max(x1, p.dot(right_));
      y0 = std::min(y0, p.dot(up_)), y1 = std::max(y1, p.dot(up_));
    }
    scale_ = 0.9 * std::min(width / std::max(x1 - x0, 1e-12), height / std::max(y1 - y0, 1e-12));
    cx_ = (x0 + x1) / 2, cy_ = (y0 + y1) / 2, w_ = width, h_ = height;
  }
  double x(const Vec3& p) const { return w_ / 2.0 + (p.dot(right_) - cx_) * scale_; }
  double y(const Vec3& p) const { return h_ / 2.0 - (p.dot(up_) - cy_) * scale_; }
  void dots(io::Picture& pic, const std::vector<Vec3>& pts, double r, io::Rgb c, int dx = 0) const {
    for (const auto& p : pts) pic.dot(x(p) + dx, y(p), r, c);
  }
  void polyline(io::Picture& pic, const std::vector<Vec3>& pts, double t, io::Rgb c, bool closed = false,
                int dx = 0) const {
    for (std::size_t i = 0; i + (closed ? 0 : 1) < pts.size(); ++i) {
      const Vec3 &p = pts[i], &q = pts[(i + 1) % pts.size()];
      pic.line(x(p) + dx, y(p), x(q) + dx, y(q), t, c);
    }
  }
  // Draws a black scale bar with end ticks from pixel (x, y) rightwards, of a round length (1, 2 or
  // 5 x 10^k units) near 120 pixels; returns that length in the points' units.
  double scale_bar(io::Picture& pic, double x, double y) const {
    const double target = 120.0 / scale_;
    const double decade = std::pow(10.0, std::floor(std::log10(target)));
    double length = decade;
    for (double f : {2.0, 5.0, 10.0})
      if (f * decade <= target * 1.5) length = f * decade;
    const double px = length * scale_;
    pic.line(x, y, x + px, y, 2, kBlack);
    pic.line(x, y - 5, x, y + 5, 2, kBlack);
    pic.line(x + px, y - 5, x + px, y + 5, 2, kBlack);
    return length;
  }

 private:
  Vec3 right_, up_;
  double scale_ = 1, cx_ = 0, cy_ = 0;
  int w_ = 0, h_ = 0;
};

std::vector<Vec3> points_of(const Cloud& c) {
  std::vector<Vec3> v;
  for (std::size_t i = 0; i < c.size(); ++i) v.push_back(c.point(i));
  return v;
}

double mean_distance_to(const std::vector<Vec3>& pts, const std::vector<Vec3>& truth, bool closed) {
  double s = 0;
  for (const auto& p : pts) s += max_distance_to_polyline({p}, truth, closed);
  return s / static_cast<double>(pts.size());
}

// Fig. 3: relative error (Table 1's measure) against noise thickness, N = 60,000, paper preset.
json fig3(const std::string& out) {
  const perf::BSplineSurface surface;
  std::vector<Vec3> feet;
  const Cloud queries = perf::test_points(surface, feet);
  json rows = json::array();
  std::printf("fig3: rho, relative error (N = 60000, sigma = rho x bounding-box diagonal, paper preset)\n");
  for (int k = 0; k <= 10; ++k) {
    const double rho = 0.001 * k;
    Random rng(60000 + k);
    std::vector<Vec3> clean, normal;
    for (int i = 0; i < 60000; ++i) {
      const double u = rng.uniform(), v = rng.uniform();
      clean.push_back(surface.at(u, v));
      normal.push_back(surface.normal(u, v));
    }
    Cloud c;
    for (const auto& p : clean) c.push_point(p.x(), p.y(), p.z());
    const double diag = c.bounds().diagonal();
    for (std::size_t i = 0; i < clean.size(); ++i) {
      const Vec3 p = clean[i] + rho * diag * rng.normal() * normal[i];
      c.x[i] = p.x(), c.y[i] = p.y(), c.z[i] = p.z();
    }
    const auto prm = resolve(Params::paper(), 0.0);
    const auto r = project_queries(c.view(), queries.view(), prm, std::nullopt, RunOptions{});
    double err = 0;
    for (std::size_t q = 0; q < r.size(); ++q)
      err += (r[q].point - feet[q]).norm() / (queries.point(q) - feet[q]).norm();
    err /= static_cast<double>(r.size());
    std::printf("  %.3f  %.4e\n", rho, err);
    rows.push_back({{"rho", rho}, {"relative_error", err}});
  }
  // The plot is drawn from these rows, with axes and labels, by scripts/docs.py (docs/plots/fig3.png).
  return {{"rows", rows}};
}

// A closed planar B-spline through 8 points: the curve of Fig. 4.
BSplineCurve closed_curve() {
  std::vector<Vec3> p;
  for (int k = 0; k < 8; ++k) {
    const double a = 2 * std::numbers::pi * k / 8, r = k % 2 ? 0.6 : 1.0;
    p.emplace_back(r * std::cos(a) * 1.3, r * std::sin(a), 0);
  }
  return interpolate_bspline(p, true);
}

// Thins `noisy` and draws it: left the noisy points, right the thinned ones, over the true curve.
json thinning_figure(const std::string& path, int number, const Cloud& noisy, const std::vector<Vec3>& truth,
                     bool closed, double az, double el) {
  Cloud thinned = noisy;
  const auto prm = resolve(Params{}, estimate_spacing(noisy.view()));
  thin_in_place(thinned, prm, RunOptions{});
  const auto before = points_of(noisy), after = points_of(thinned);
  const double d0 = mean_distance_to(before, truth, closed), d1 = mean_distance_to(after, truth, closed);
  io::Picture pic(1000, 480);
  const View v(before, 480, 480, az, el);
  for (int side : {0, 500}) v.polyline(pic, truth, 1.5, kBlue, closed, side);
  v.dots(pic, before, 1.6, kGrey, 0);
  v.dots(pic, after, 1.6, kRed, 500);
  const double bar = v.scale_bar(pic, 20, 465);
  pic.write_png(path);
  std::printf("fig%d: %zu points, h = %.4g; mean distance to the true curve %.4g -> %.4g (%.2fx closer)\n",
              number, noisy.size(), prm.h, d0, d1, d0 / d1);
  return {{"figure", number}, {"scale_bar", bar},           {"points", noisy.size()},
          {"h", prm.h},       {"mean_distance_before", d0}, {"mean_distance_after", d1}};
}

json fig4(const std::string& out) {
  const BSplineCurve c = closed_curve();
  const auto truth = sample_curve(c, 2000);
  Random rng(4);
  Cloud noisy;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 p = c.at(rng.uniform(c.first(), c.last())) + Vec3(rng.normal(), rng.normal(), 0) * 0.03;
    noisy.push_point(p.x(), p.y(), 0);
  }
  return thinning_figure(out + "/fig4.png", 4, noisy, truth, true, 0, 90);
}

json fig5(const std::string& out) {
  auto helix = [](double t) { return Vec3(std::cos(t), std::sin(t), 0.15 * t); };
  std::vector<Vec3> truth;
  for (int k = 0; k <= 3000; ++k) truth.push_back(helix(6 * std::numbers::pi * k / 3000));
  Random rng(5);
  Cloud noisy;
  for (int i = 0; i < 1000; ++i) {
    const Vec3 p =
        helix(rng.uniform(0, 6 * std::numbers::pi)) + Vec3(rng.normal(), rng.normal(), rng.normal()) * 0.03;
    noisy.push_point(p.x(), p.y(), p.z());
  }
  return thinning_figure(out + "/fig5.png", 5, noisy, truth, false, 20, 25);
}

json fig7(const std::string& out) {
  Random rng(7);
  Cloud torus;
  std::vector<Vec3> truth;
  while (torus.size() < 6000) {
    const double t = rng.uniform(0, 2 * std::numbers::pi), f = rng.uniform(0, 2 * std::numbers::pi);
    if (rng.uniform() * 1.4 > 1 + 0.4 * std::cos(f)) continue;
    const Vec3 n(std::cos(f) * std::cos(t), std::cos(f) * std::sin(t), std::sin(f));
    const Vec3 p = Vec3(std::cos(t), std::sin(t), 0) + (0.4 + 0.005 * rng.normal()) * n;
    torus.push_point(p.x(), p.y(), p.z());
    truth.push_back(n);
  }
  NormalStats stats;
  const auto normals = estimate_normals(torus.view(), resolve(Params{}, estimate_spacing(torus.view())),
                                        NormalOptions{}, RunOptions{}, nullptr, &stats);
  double angle = 0;
  std::size_t outward = 0;
  for (std::size_t i = 0; i < normals.size(); ++i) {
    angle += std::acos(std::min(1.0, std::abs(normals[i].dot(truth[i])))) * 180 / std::numbers::pi;
    outward += normals[i].dot(truth[i]) > 0;
  }
  const auto pts = points_of(torus);
  io::Picture pic(800, 560);
  const View v(pts, 800, 560, 30, 35);
  for (std::size_t i = 0; i < pts.size(); i += 3) {
    const Vec3 tip = pts[i] + 0.08 * normals[i];
    pic.line(v.x(pts[i]), v.y(pts[i]), v.x(tip), v.y(tip), 1, normals[i].dot(truth[i]) > 0 ? kRed : kBlue);
    pic.dot(v.x(pts[i]), v.y(pts[i]), 1.2, kBlack);
  }
  const double bar = v.scale_bar(pic, 20, 545);
  pic.write_png(out + "/fig7.png");
  angle /= static_cast<double>(normals.size());
  std::printf(
      "fig7: torus, %zu points: mean angle error %.3f deg, %zu of %zu oriented outwards, %zu flipped\n",
      pts.size(), angle, outward, pts.size(), stats.flipped);
  return {{"figure", 7},
          {"scale_bar", bar},
          {"points", pts.size()},
          {"mean_angle_error_deg", angle},
          {"oriented_outwards", outward}};
}

json fig8(const std::string& out) {
  Random rng(8);
  Cloud cyl;
  for (int i = 0; i < 12516; ++i) {
    const double t = rng.uniform(0, 2 * std::numbers::pi), r = 1 + 0.01 * rng.normal();
    cyl.push_point(r * std::cos(t), r * std::sin(t), rng.uniform(0, 4));
  }
  const auto prm = resolve(Params{}, estimate_spacing(cyl.view()));
  std::vector<std::vector<Vec3>> curves(2);
  for (int k = 0; k <= 100; ++k) {
    const double s = k / 100.0;
    curves[0].emplace_back(1.4 * std::cos(-1 + 2.2 * s), 1.4 * std::sin(-1 + 2.2 * s),
                           0.5 + 3 * s);  // a helix arc outside
    curves[1].emplace_back(0.6 * std::cos(3 * s), 0.6 * std::sin(3 * s),
                           2 + std::sin(6 * s));  // a wavy arc inside
  }
  const auto pts = points_of(cyl);
  io::Picture pic(700, 700);
  const View v(pts, 700, 700, 60, 20);
  v.dots(pic, pts, 0.8, kGrey);
  json rows = json::array();
  for (const auto& c : curves) {
    const auto projected = project_points(cyl.view(), sample_polyline(c, 200), prm, RunOptions{});
    const auto fitted = interpolate_bspline(smooth_polyline(projected, 1.0));
    const auto drawn = sample_curve(fitted, 1000);
    double mean = 0, worst = 0;
    for (const auto& p : drawn) {
      const double d = std::abs(std::hypot(p.x(), p.y()) - 1);
      mean += d / 1000, worst = std::max(worst, d);
    }
    v.polyline(pic, c, 1.5, kBlue);
    v.polyline(pic, drawn, 2.5, kRed);
    std::printf(
        "fig8: curve onto the cylinder (12516 points, noise 0.01): B-spline mean distance %.4g, max %.4g\n",
        mean, worst);
    rows.push_back({{"mean_distance", mean}, {"max_distance", worst}});
  }
  const double bar = v.scale_bar(pic, 20, 685);
  pic.write_png(out + "/fig8.png");
  return {{"figure", 8}, {"scale_bar", bar}, {"points", 12516}, {"curves", rows}};
}

json fig10(const std::string& out) {
  // A CT-like slice: a bright cortical ring (an off-round bone section) in soft tissue, with noise.
  io::GreyImage g;
  g.width = 256, g.height = 256;
  Random rng(10);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) {
      const double a = std::atan2(y - 128.0, x - 128.0), r = std::hypot(x - 128.0, (y - 128.0) * 1.15);
      const double wall = 70 + 10 * std::sin(3 * a) + 6 * std::cos(2 * a);
      double v = std::abs(r - wall) < 6 ? 210 : r < wall ? 90 : 50;
      v += 25 * rng.normal();
      g.pixel.push_back(static_cast<std::uint16_t>(std::clamp(v, 0.0, 255.0)));
    }
  const Cloud pixels = io::image_cloud(g, 160);
  const auto prm = resolve(Params{}, estimate_spacing(pixels.view()));
  const Bounds b = pixels.bounds();
  ContourOptions o;
  o.tolerance = 0.05;
  const auto r =
      fit_contour(pixels.view(),
                  circle_points((b.min + b.max) / 2, 0.5 * (b.max - b.min).head<2>().maxCoeff(), o.samples),
                  prm, o, RunOptions{});
  io::Picture pic = io::Picture::from_grey(g);
  const View identity({Vec3(0, 0, 0), Vec3(255, 255, 0)}, 256, 256);
  for (std::size_t i = 0; i < r.start.size(); ++i)
    pic.line(r.start[i].x(), r.start[i].y(), r.start[(i + 1) % r.start.size()].x(),
             r.start[(i + 1) % r.start.size()].y(), 1.5, kBlue);
  const auto drawn = sample_curve(r.curve, 1000);
  for (std::size_t i = 0; i < drawn.size(); ++i)
    pic.line(drawn[i].x(), drawn[i].y(), drawn[(i + 1) % drawn.size()].x(), drawn[(i + 1) % drawn.size()].y(),
             1.5, kRed);
  const double bar = identity.scale_bar(pic, 10, 248);
  pic.write_png(out + "/fig10.png");
  double worst = 0;
  for (const auto& p : drawn) {
    const double a = std::atan2(p.y() - 128.0, p.x() - 128.0);
    worst = std::max(worst, std::abs(std::hypot(p.x() - 128.0, (p.y() - 128.0) * 1.15) -
                                     (70 + 10 * std::sin(3 * a) + 6 * std::cos(2 * a))));
  }
  std::printf(
      "fig10: %zu pixels >= 160 of 256 x 256; %d rounds (%s); farthest from the ring's centre line %.3g px "
      "(ring half-width 6)\n",
      pixels.size(), r.rounds, r.converged ? "converged" : "round limit", worst);
  return {{"figure", 10},       {"scale_bar", bar},         {"pixels", pixels.size()},
          {"rounds", r.rounds}, {"converged", r.converged}, {"max_offset_px", worst}};
}

// MLS for Fig. 11: each point moved onto a weighted quadratic fitted in its neighbours' PCA frame.
std::vector<Vec3> mls_2d(const Cloud& c, std::size_t k) {
  const Neighbours g = nearest_neighbours(c.view(), k, RunOptions{});
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < c.size(); ++i) {
    std::vector<std::uint32_t> set(g.of(i).begin(), g.of(i).end());
    set.push_back(static_cast<std::uint32_t>(i));
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (auto j : set) mean += c.point(j).head<2>();
    mean /= static_cast<double>(set.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (auto j : set) cov += (c.point(j).head<2>() - mean) * (c.point(j).head<2>() - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const Eigen::Vector2d n = eig.eigenvectors().col(0), t = eig.eigenvectors().col(1);
    const double h2 = (c.point(g.of(i).back()).head<2>() - c.point(i).head<2>()).squaredNorm() + 1e-300;
    Eigen::MatrixXd A(set.size(), 3);
    Eigen::VectorXd y(set.size());
    for (std::size_t r = 0; r < set.size(); ++r) {
      const Eigen::Vector2d d = c.point(set[r]).head<2>() - c.point(i).head<2>();
      const double w = std::exp(-d.squaredNorm() / h2), s = d.dot(t);
      A.row(static_cast<Eigen::Index>(r)) << w, w * s, w * s * s;
      y(static_cast<Eigen::Index>(r)) = w * d.dot(n);
    }
    const Eigen::Vector3d coef = A.colPivHouseholderQr().solve(y);
    const Eigen::Vector2d p = c.point(i).head<2>() + coef(0) * n;  // the fit's value at the point itself
    out.emplace_back(p.x(), p.y(), 0);
  }
  return out;
}

json fig11(const std::string& out) {
  auto f = [](double x) { return Vec3(x, 0.35 * std::sin(2.5 * x) + 0.1 * x * x, 0); };
  std::vector<Vec3> truth;
  for (int k = 0; k <= 4000; ++k) truth.push_back(f(-2 + 4.0 * k / 4000));
  Random rng(11);
  Cloud noisy;
  for (int i = 0; i < 1511; ++i) {
    const Vec3 p = f(rng.uniform(-2, 2)) + Vec3(0, rng.normal(), 0) * 0.06;
    noisy.push_point(p.x(), p.y(), 0);
  }
  // Both methods on neighbourhoods of about 100 points: the band is thick against the spacing
  // (sigma = 0.06, about 20 spacings), so the defaults' 16 neighbours barely thin it.
  Params p;
  p.min_support = 100;
  Cloud lsp = noisy;
  thin_in_place(lsp, resolve(p, estimate_spacing(noisy.view())), RunOptions{});
  const auto mls = mls_2d(noisy, 100);
  const auto before = points_of(noisy), after = points_of(lsp);
  const double d0 = mean_distance_to(before, truth, false), dm = mean_distance_to(mls, truth, false),
               dl = mean_distance_to(after, truth, false);
  io::Picture pic(1000, 420);
  const View v(before, 480, 420);
  for (int side : {0, 500}) {
    v.dots(pic, before, 1.3, kGrey, side);
    v.polyline(pic, truth, 1.2, kBlue, false, side);
  }
  v.dots(pic, mls, 1.6, kGreen, 0);
  v.dots(pic, after, 1.6, kRed, 500);
  const double bar = v.scale_bar(pic, 20, 405);
  pic.write_png(out + "/fig11.png");
  std::printf(
      "fig11: 1511 points; mean distance to the true curve: input %.4g, MLS (quadratic, k = 100) %.4g, LSP "
      "(min-support 100) %.4g\n",
      d0, dm, dl);
  return {{"figure", 11},
          {"scale_bar", bar},
          {"points", 1511},
          {"mean_distance_input", d0},
          {"mean_distance_mls", dm},
          {"mean_distance_lsp", dl}};
}

json fig_register(const std::string& out) {
  const perf::BSplineSurface surface;
  Random rng(12);
  Cloud target, source;
  for (int i = 0; i < 20000; ++i) {
    const double u = rng.uniform(), v = rng.uniform();
    const Vec3 p = surface.at(u, v) + 0.02 * rng.normal() * surface.normal(u, v);
    target.push_point(p.x(), p.y(), p.z());
  }
  Eigen::Matrix4d moved = Eigen::Matrix4d::Identity();
  moved.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(15 * std::numbers::pi / 180, Vec3(0.3, 0.5, 1).normalized()).toRotationMatrix();
  const Vec3 centre = surface.at(0.5, 0.5);  // turned about the patch's centre, then shifted
  moved.topRightCorner<3, 1>() = centre + Vec3(0.3, -0.2, 0.1) - moved.topLeftCorner<3, 3>() * centre;
  for (int i = 0; i < 3000; ++i) {
    const double u = rng.uniform(0.2, 0.8), v = rng.uniform(0.2, 0.8);
    const Vec3 p = moved.topLeftCorner<3, 3>() * surface.at(u, v) + moved.topRightCorner<3, 1>();
    source.push_point(p.x(), p.y(), p.z());
  }
  IcpOptions o;
  o.max_iters = 200;
  const IcpResult r = register_icp(source.view(), target.view(),
                                   resolve(Params{}, estimate_spacing(target.view())), o, RunOptions{});
  std::vector<Vec3> after;
  for (std::size_t i = 0; i < source.size(); ++i)
    after.push_back(r.transform.topLeftCorner<3, 3>() * source.point(i) + r.transform.topRightCorner<3, 1>());
  const auto tp = points_of(target), sp = points_of(source);
  io::Picture pic(1000, 480);
  const View v(tp, 480, 480, 25, 30);
  for (int side : {0, 500}) v.dots(pic, tp, 0.7, kGrey, side);
  v.dots(pic, sp, 1.2, kBlue, 0);
  v.dots(pic, after, 1.2, kRed, 500);
  const double bar = v.scale_bar(pic, 20, 465);
  pic.write_png(out + "/register.png");
  const double rot = rotation_angle_between(r.transform, moved.inverse()) * 180 / std::numbers::pi;
  std::printf(
      "register: 15 degree misalignment; %d iterations, rms %.4g, rotation error %.3g deg, translation error "
      "%.3g\n",
      r.iterations, r.rms, rot, translation_between(r.transform, moved.inverse()));
  return {{"figure", "register"},
          {"scale_bar", bar},
          {"iterations", r.iterations},
          {"rms", r.rms},
          {"rotation_error_deg", rot}};
}

}  // namespace

int main(int argc, char** argv) {
  const std::map<std::string, std::function<json(const std::string&)>> figures = {
      {"fig3", fig3}, {"fig4", fig4},   {"fig5", fig5},   {"fig7", fig7},
      {"fig8", fig8}, {"fig10", fig10}, {"fig11", fig11}, {"register", fig_register}};
  const std::string which = argc > 1 ? argv[1] : "all", out = argc > 2 ? argv[2] : ".";
  if (which != "all" && !figures.count(which)) {
    std::fprintf(stderr, "usage: figures fig3|fig4|fig5|fig7|fig8|fig10|fig11|register|all [out_dir]\n");
    return 2;
  }
  for (const auto& [name, make] : figures) {
    if (which != "all" && which != name) continue;
    json j = perf::record_head("figures", argc, argv);
    j["figure"] = name;
    j.update(make(out));
    std::ofstream(out + "/" + name + ".json") << j.dump(2) << "\n";
  }
  return 0;
}
