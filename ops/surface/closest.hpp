// Points of space onto a B-spline surface: the closest point by Newton's method in (u, v), and the
// parameterization of a cloud by it (seeded from a grid of surface samples); the fold-over count.
#pragma once

#include <lsproj/bspline.hpp>
#include <lsproj/params.hpp>

#include <vector>

namespace lsproj {

struct SurfaceFoot {
  double u = 0, v = 0;
  double distance = 0;  // signed: along the surface normal su x sv
  bool inside = true;   // false: the unconstrained closest point lies beyond the domain's edge
};

// The closest point of `s` to x from the start (u0, v0): Newton on |s(u, v) - x|^2 / 2 (Gauss-Newton
// where the Hessian is not positive definite, or everywhere when !newton: for points already near
// their foot, where it converges as fast for half the work), steps clipped to [0, 1]^2.
SurfaceFoot closest_point(const BSplineSurface& s, const Vec3& x, double u0, double v0, bool newton = true,
                          int max_iters = 30);

// A grid of `nu` x `nv` surface samples for seeding closest_point, with a k-d tree over them.
class SurfaceSeeds {
 public:
  SurfaceSeeds(const BSplineSurface& s, std::size_t nu, std::size_t nv);
  ~SurfaceSeeds();
  // The parameters of the sample nearest x and its distance.
  void nearest(const Vec3& x, double& u, double& v, double& distance) const;
  // Half the largest diagonal of a grid cell: no surface point is farther from its nearest sample.
  double cell_radius() const { return cell_radius_; }

 private:
  struct Tree;
  std::vector<double> x_, y_, z_, u_, v_;
  double cell_radius_ = 0;
  Tree* tree_ = nullptr;
};

// Parameter domain cells of a g x g grid (g = 4 per knot span, at least 32) where the normal at a
// corner points against the normal at the cell's centre, or the centre's normal vanishes.
std::size_t count_fold_overs(const BSplineSurface& s, const RunOptions& run);

}  // namespace lsproj
