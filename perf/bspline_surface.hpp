// The bicubic B-spline surface of the paper's experiments (Table 1, the normals benchmark): a
// clamped uniform 7 x 7 control net over a 10 x 10 square, with derivatives and orthogonal projection.
#pragma once

#include <lsproj/bspline.hpp>
#include <lsproj/cloud.hpp>
#include "core/bspline_basis.hpp"
#include "ops/surface/closest.hpp"

#include <array>
#include <cmath>
#include <vector>

namespace lsproj::perf {

// The library's clamped uniform bicubic surface over [0, 1]^2 with 7 x 7 control points spanning a
// 10 x 10 square, heights 1.5 sin(i) cos(0.8 j), with the calls the benchmarks make of it.
class BSplineSurface {
 public:
  BSplineSurface() : s_(clamped_surface(3, 3, 7, 7)) {
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j)
        s_.pole(static_cast<std::size_t>(i), static_cast<std::size_t>(j)) =
            Vec3(10.0 * i / 6, 10.0 * j / 6, 1.5 * std::sin(i) * std::cos(0.8 * j));
  }

  Vec3 at(double u, double v) const { return s_.at(u, v); }
  // Unit normal S_u x S_v (its z is positive over this surface).
  Vec3 normal(double u, double v) const {
    const SurfaceJet j = surface_jet(s_, u, v, 1);
    return j.su.cross(j.sv).normalized();
  }

  // Orthogonal projection of q: the best of a 61 x 61 grid, then Newton's method (closest_point).
  Vec3 foot(const Vec3& q) const {
    double bu = 0, bv = 0, best = 1e300;
    for (int i = 0; i <= 60; ++i)
      for (int j = 0; j <= 60; ++j) {
        const double d = (at(i / 60.0, j / 60.0) - q).squaredNorm();
        if (d < best) best = d, bu = i / 60.0, bv = j / 60.0;
      }
    const SurfaceFoot f = closest_point(s_, q, bu, bv);
    return at(f.u, f.v);
  }

 private:
  lsproj::BSplineSurface s_;
};

// The 20 test points of Table 1 on a curve 0.5 above the surface (a cubic arc in parameter space,
// lifted in z), and their orthogonal projections onto the surface (the ground truth).
inline Cloud test_points(const BSplineSurface& surface, std::vector<Vec3>& feet) {
  Cloud queries;
  feet.clear();
  for (int k = 0; k < 20; ++k) {
    const double s = (k + 0.5) / 20;
    const Vec3 q = surface.at(0.15 + 0.7 * s, 0.3 + 0.4 * s * s * (3 - 2 * s)) + Vec3(0, 0, 0.5);
    queries.push_point(q.x(), q.y(), q.z());
    feet.push_back(surface.foot(q));
  }
  return queries;
}

}  // namespace lsproj::perf
