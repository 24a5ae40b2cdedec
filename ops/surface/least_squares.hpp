// Least-squares B-spline surfaces: the control points that fit samples (u_k, v_k) -> x_k with a
// thin-plate fairing term, solved through the banded normal equations (docs/surface.md).
#pragma once

#include <lsproj/bspline.hpp>
#include <lsproj/params.hpp>

#include <span>

namespace lsproj {

// Samples of a surface: parameters and the points they map to.
struct SurfaceSamples {
  std::vector<double> u, v;
  std::vector<Vec3> x;
  std::size_t size() const { return x.size(); }
};

// Replaces the control points of `s` (degrees, counts and knots kept) by those minimising
//   sum_k |s(u_k, v_k) - x_k|^2 + lambda (N / m) E(s),
// E the thin-plate energy with each derivative scaled to the knot spacing (so E is the squared
// second differences of a control net, in lengths squared), N samples, m control points. Throws
// std::invalid_argument when the system is singular (too few samples for the net).
void fit_controls(BSplineSurface& s, const SurfaceSamples& samples, double lambda, const RunOptions& run);

// The Gauss-Legendre nodes and weights of n points on [0, 1].
void gauss_legendre(int n, std::vector<double>& nodes, std::vector<double>& weights);

}  // namespace lsproj
