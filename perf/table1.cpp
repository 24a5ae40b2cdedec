// The paper's Table 1 (spec §5): a bicubic B-spline surface, clouds of N random samples of it, 20
// test points on a curve above it, ground truth by Newton-Raphson orthogonal projection onto the
// surface. Columns: N, passes, final sub-cloud, seconds for the 20 queries (direct and fast), and the
// relative error (1/l) sum |q'_i - q^S_i| / |q_i - q^S_i|. Usage: table1 [json=table1.json]
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "engine/synthetic.hpp"

#include <nlohmann/json.hpp>
#include <unsupported/Eigen/Splines>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

using namespace lsproj;

namespace {

using Basis = Eigen::Spline<double, 3, 3>;

// A clamped uniform bicubic B-spline surface over [0, 1]^2 with 7 x 7 control points spanning a
// 10 x 10 square, heights 1.5 sin(i) cos(0.8 j).
class BSplineSurface {
 public:
  BSplineSurface() : knots_(11) {
    knots_ << 0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1;
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j) ctrl_[i][j] = Vec3(10.0 * i / 6, 10.0 * j / 6, 1.5 * std::sin(i) * std::cos(0.8 * j));
  }

  // S and its partial derivatives up to second order at (u, v): [S, Su, Sv, Suu, Suv, Svv].
  std::array<Vec3, 6> jet(double u, double v) const {
    const auto su = Basis::Span(u, 3, knots_), sv = Basis::Span(v, 3, knots_);
    const auto bu = Basis::BasisFunctionDerivatives(u, 2, 3, knots_), bv = Basis::BasisFunctionDerivatives(v, 2, 3, knots_);
    std::array<Vec3, 6> out{};
    for (auto& o : out) o.setZero();
    for (int a = 0; a <= 3; ++a)
      for (int b = 0; b <= 3; ++b) {
        const Vec3& P = ctrl_[su - 3 + a][sv - 3 + b];
        out[0] += bu(0, a) * bv(0, b) * P;
        out[1] += bu(1, a) * bv(0, b) * P;
        out[2] += bu(0, a) * bv(1, b) * P;
        out[3] += bu(2, a) * bv(0, b) * P;
        out[4] += bu(1, a) * bv(1, b) * P;
        out[5] += bu(0, a) * bv(2, b) * P;
      }
    return out;
  }
  Vec3 at(double u, double v) const { return jet(u, v)[0]; }

  // Orthogonal projection of q: the best of a 60 x 60 grid, then Newton-Raphson on |S - q|^2.
  Vec3 foot(const Vec3& q) const {
    double bu = 0, bv = 0, best = 1e300;
    for (int i = 0; i <= 60; ++i)
      for (int j = 0; j <= 60; ++j) {
        const double d = (at(i / 60.0, j / 60.0) - q).squaredNorm();
        if (d < best) best = d, bu = i / 60.0, bv = j / 60.0;
      }
    for (int it = 0; it < 50; ++it) {
      const auto J = jet(bu, bv);
      const Vec3 r = J[0] - q;
      const double gu = r.dot(J[1]), gv = r.dot(J[2]);
      const double huu = J[1].dot(J[1]) + r.dot(J[3]), huv = J[1].dot(J[2]) + r.dot(J[4]), hvv = J[2].dot(J[2]) + r.dot(J[5]);
      const double det = huu * hvv - huv * huv;
      if (!(det > 0)) break;
      const double du = (hvv * gu - huv * gv) / det, dv = (huu * gv - huv * gu) / det;
      bu = std::clamp(bu - du, 0.0, 1.0);
      bv = std::clamp(bv - dv, 0.0, 1.0);
      if (std::abs(du) + std::abs(dv) < 1e-15) break;
    }
    return at(bu, bv);
  }

 private:
  Basis::KnotVectorType knots_;
  Vec3 ctrl_[7][7];
};

}  // namespace

int main(int argc, char** argv) {
  const std::string json_path = argc > 1 ? argv[1] : "table1.json";
  const BSplineSurface surface;
  // 20 test points on a curve 0.5 above the surface (a cubic arc in parameter space, lifted in z).
  Cloud queries;
  std::vector<Vec3> feet;
  for (int k = 0; k < 20; ++k) {
    const double s = (k + 0.5) / 20;
    const Vec3 q = surface.at(0.15 + 0.7 * s, 0.3 + 0.4 * s * s * (3 - 2 * s)) + Vec3(0, 0, 0.5);
    queries.push_point(q.x(), q.y(), q.z());
    feet.push_back(surface.foot(q));
  }
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::printf("Table 1: bicubic B-spline surface over 10 x 10 units, 20 test points 0.5 above it\n");
  std::printf("%8s %-8s %7s %8s %12s %12s %10s\n", "N", "preset", "passes", "sub-cloud", "direct s", "fast s", "rel. error");
  for (std::size_t n : {10000u, 30000u, 60000u, 100000u, 200000u, 300000u}) {
    Random rng(n);
    Cloud cloud;
    cloud.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 p = surface.at(rng.uniform(), rng.uniform());
      cloud.push_point(p.x(), p.y(), p.z());
    }
    const double spacing = estimate_spacing(cloud.view());
    for (const auto& [preset, params] : {std::pair{"paper", Params::paper()}, std::pair{"default", Params{}}}) {
      const auto prm = resolve(params, spacing);
      RunOptions exact;
      exact.exact = true;
      exact.threads = 1;
      RunOptions fast;
      fast.threads = 1;
      auto t0 = std::chrono::steady_clock::now();
      const auto a = project_queries(cloud.view(), queries.view(), prm, std::nullopt, exact);
      const double direct_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      t0 = std::chrono::steady_clock::now();
      const auto b = project_queries(cloud.view(), queries.view(), prm, std::nullopt, fast);
      const double fast_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      double passes = 0, support = 0, error = 0;
      bool same = true;
      for (std::size_t k = 0; k < a.size(); ++k) {
        passes += a[k].iterations;
        support += static_cast<double>(a[k].support);
        error += (a[k].point - feet[k]).norm() / (queries.point(k) - feet[k]).norm();
        same = same && a[k].iterations == b[k].iterations && a[k].support == b[k].support;
      }
      const double l = static_cast<double>(a.size());
      std::printf("%8zu %-8s %7.2f %8.1f %12.4f %12.4f %10.3e%s\n", n, preset, passes / l, support / l, direct_s, fast_s,
                  error / l, same ? "" : "  (fast path differs!)");
      std::fflush(stdout);
      rows.push_back({{"n", n}, {"preset", preset}, {"h", prm.h}, {"mean_passes", passes / l}, {"mean_sub_cloud", support / l},
                      {"direct_seconds", direct_s}, {"fast_seconds", fast_s}, {"relative_error", error / l},
                      {"fast_equals_direct", same}});
    }
  }
  std::ofstream(json_path) << rows.dump(2) << "\n";
  std::printf("times on 1 thread; the paper: 0.48 s for 20 queries on 300,000 points (Pentium IV 1.7 GHz)\n");
  std::printf("written: %s\n", json_path.c_str());
  return 0;
}
