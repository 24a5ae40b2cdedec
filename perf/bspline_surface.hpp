// The bicubic B-spline surface of the paper's experiments (Table 1, the normals benchmark): a
// clamped uniform 7 x 7 control net over a 10 x 10 square, with derivatives and orthogonal projection.
#pragma once

#include <lsproj/cloud.hpp>

#include <Eigen/Geometry>
#include <unsupported/Eigen/Splines>

#include <algorithm>
#include <array>
#include <cmath>

namespace lsproj::perf {

using Basis = Eigen::Spline<double, 3, 3>;

// A clamped uniform bicubic B-spline surface over [0, 1]^2 with 7 x 7 control points spanning a
// 10 x 10 square, heights 1.5 sin(i) cos(0.8 j).
class BSplineSurface {
 public:
  BSplineSurface() : knots_(11) {
    knots_ << 0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1;
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j)
        ctrl_[i][j] = Vec3(10.0 * i / 6, 10.0 * j / 6, 1.5 * std::sin(i) * std::cos(0.8 * j));
  }

  // S and its partial derivatives up to second order at (u, v): [S, Su, Sv, Suu, Suv, Svv].
  std::array<Vec3, 6> jet(double u, double v) const {
    const auto su = Basis::Span(u, 3, knots_), sv = Basis::Span(v, 3, knots_);
    const auto bu = Basis::BasisFunctionDerivatives(u, 2, 3, knots_),
               bv = Basis::BasisFunctionDerivatives(v, 2, 3, knots_);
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
  // Unit normal S_u x S_v (its z is positive over this surface).
  Vec3 normal(double u, double v) const {
    const auto J = jet(u, v);
    return J[1].cross(J[2]).normalized();
  }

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
      const double huu = J[1].dot(J[1]) + r.dot(J[3]), huv = J[1].dot(J[2]) + r.dot(J[4]),
                   hvv = J[2].dot(J[2]) + r.dot(J[5]);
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
