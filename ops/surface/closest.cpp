#include "ops/surface/closest.hpp"

#include "core/bspline_basis.hpp"
#include "engine/kdtree.hpp"
#include "engine/scheduler.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <atomic>
#include <cmath>

namespace lsproj {

namespace {
// Newton stops once a step would move (u, v) less than this: 1e-10 of the domain is far below any
// distance that matters (a patch of 1 km, 0.1 um).
constexpr double kParameterTolerance = 1e-10;
}  // namespace

SurfaceFoot closest_point(const BSplineSurface& s, const Vec3& x, double u, double v, bool newton,
                          int max_iters) {
  u = std::clamp(u, 0.0, 1.0);
  v = std::clamp(v, 0.0, 1.0);
  const int order = newton ? 2 : 1;  // Gauss-Newton needs no second derivatives
  SurfaceJet j = surface_jet(s, u, v, order);
  double r2 = (j.s - x).squaredNorm();
  for (int it = 0; it < max_iters; ++it) {
    const Vec3 r = j.s - x;
    const Eigen::Vector2d g(j.su.dot(r), j.sv.dot(r));
    Eigen::Matrix2d gn;  // Gauss-Newton part, positive semi-definite
    gn << j.su.dot(j.su), j.su.dot(j.sv), j.su.dot(j.sv), j.sv.dot(j.sv);
    Eigen::Matrix2d h = gn;
    if (newton) {
      h(0, 0) += j.suu.dot(r);
      h(0, 1) += j.suv.dot(r);
      h(1, 0) += j.suv.dot(r);
      h(1, 1) += j.svv.dot(r);
    }
    Eigen::LLT<Eigen::Matrix2d> llt(h);
    if (llt.info() != Eigen::Success) llt.compute(gn + 1e-12 * gn.trace() * Eigen::Matrix2d::Identity());
    if (llt.info() != Eigen::Success) break;
    const Eigen::Vector2d step = -llt.solve(g);
    if (!(step.lpNorm<Eigen::Infinity>() > kParameterTolerance)) break;  // converged (or NaN)
    double tu = std::clamp(u + step(0), 0.0, 1.0), tv = std::clamp(v + step(1), 0.0, 1.0);
    if (tu == u && tv == v) break;  // pressed against the domain's edge
    // Halve a step that takes the surface farther away (far from the surface Newton overshoots).
    SurfaceJet next = surface_jet(s, tu, tv, order);
    double next_r2 = (next.s - x).squaredNorm();
    for (int half = 0; half < 8 && next_r2 > r2; ++half) {
      tu = 0.5 * (tu + u);
      tv = 0.5 * (tv + v);
      next = surface_jet(s, tu, tv, order);
      next_r2 = (next.s - x).squaredNorm();
    }
    if (next_r2 > r2) break;  // no step helps: at the minimum to rounding
    u = tu;
    v = tv;
    j = next;
    r2 = next_r2;
  }
  SurfaceFoot f;
  f.u = u;
  f.v = v;
  const Vec3 r = x - j.s;
  const Vec3 n = j.su.cross(j.sv);
  const double nn = n.norm();
  f.distance = nn > 0 ? r.dot(n) / nn : r.norm();
  // At a clipped edge the point is outside when moving beyond the edge would bring it nearer:
  // the residual leans outwards by more than rounding.
  const double lean_u = j.su.dot(r) / std::max(j.su.norm() * r.norm(), 1e-300);
  const double lean_v = j.sv.dot(r) / std::max(j.sv.norm() * r.norm(), 1e-300);
  constexpr double kLean = 1e-6;
  f.inside = !((u <= 0.0 && lean_u < -kLean) || (u >= 1.0 && lean_u > kLean) ||
               (v <= 0.0 && lean_v < -kLean) || (v >= 1.0 && lean_v > kLean));
  return f;
}

struct SurfaceSeeds::Tree {
  explicit Tree(const CloudView& view) : tree(view, 8) {}
  CloudTree tree;
};

SurfaceSeeds::SurfaceSeeds(const BSplineSurface& s, std::size_t nu, std::size_t nv) {
  std::vector<Vec3> grid(nu * nv);
  for (std::size_t i = 0; i < nu; ++i)
    for (std::size_t j = 0; j < nv; ++j) {
      const double u = static_cast<double>(i) / static_cast<double>(nu - 1);
      const double v = static_cast<double>(j) / static_cast<double>(nv - 1);
      grid[i * nv + j] = s.at(u, v);
      x_.push_back(grid[i * nv + j].x());
      y_.push_back(grid[i * nv + j].y());
      z_.push_back(grid[i * nv + j].z());
      u_.push_back(u);
      v_.push_back(v);
    }
  for (std::size_t i = 0; i + 1 < nu; ++i)
    for (std::size_t j = 0; j + 1 < nv; ++j) {
      const Vec3 &a = grid[i * nv + j], &b = grid[i * nv + j + 1], &c = grid[(i + 1) * nv + j],
                 &d = grid[(i + 1) * nv + j + 1];
      cell_radius_ = std::max({cell_radius_, 0.5 * (a - d).norm(), 0.5 * (b - c).norm()});
    }
  tree_ = new Tree(CloudView{x_, y_, z_});
}

SurfaceSeeds::~SurfaceSeeds() {
  delete tree_;
}

void SurfaceSeeds::nearest(const Vec3& x, double& u, double& v, double& distance) const {
  std::size_t index = 0;
  double d2 = 0;
  const double q[3] = {x.x(), x.y(), x.z()};
  tree_->tree.tree.knnSearch(q, 1, &index, &d2);
  u = u_[index];
  v = v_[index];
  distance = std::sqrt(d2);
}

std::size_t count_fold_overs(const BSplineSurface& s, const RunOptions& run) {
  const std::size_t spans = std::max(s.count_u - static_cast<std::size_t>(s.degree_u),
                                     s.count_v - static_cast<std::size_t>(s.degree_v));
  const std::size_t g = std::max<std::size_t>(32, 4 * spans);
  const auto normal = [&](double u, double v) {
    const SurfaceJet j = surface_jet(s, u, v, 1);
    return Vec3(j.su.cross(j.sv));
  };
  std::atomic<std::size_t> folds{0};
  RunOptions rows = run;
  rows.block_size = 1;
  for_each_block(g, rows, [&](std::size_t begin, std::size_t end) {
    std::size_t here = 0;
    for (std::size_t i = begin; i < end; ++i)
      for (std::size_t j = 0; j < g; ++j) {
        const double u0 = static_cast<double>(i) / g, u1 = static_cast<double>(i + 1) / g;
        const double v0 = static_cast<double>(j) / g, v1 = static_cast<double>(j + 1) / g;
        const Vec3 c = normal(0.5 * (u0 + u1), 0.5 * (v0 + v1));
        bool fold = !(c.norm() > 0);
        const double corners[4][2] = {{u0, v0}, {u1, v0}, {u0, v1}, {u1, v1}};
        for (const auto& uv : corners) fold = fold || !(normal(uv[0], uv[1]).dot(c) > 0);
        here += fold;
      }
    folds += here;
  });
  return folds.load();
}

}  // namespace lsproj
