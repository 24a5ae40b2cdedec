// The weighted sums the surface fit (engine/fit.cpp) reads off its set: pure functions over spans of
// structure-of-arrays offsets from the query and their weights. No I/O, no threads, no allocation.
// Every instruction set sums in the same 8 logical lanes (kernels/isa_unit.hpp), so all give the
// same bits, and the fast path and the direct evaluation, which hand the fit the same set in the
// same order, fit the same numbers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace lsproj::kernels {

// The set's offsets d_i and weights a_i, all of one length.
struct FitPoints {
  std::span<const double> dx, dy, dz, alpha;
  std::span<const std::uint32_t> at = {};  // the points' positions in the index (the fit's normals)
};

// sum a, sum a^2, sum a d, and the largest |coordinate| of any d.
struct SetSums {
  double c0 = 0.0, a2 = 0.0, c[3] = {0.0, 0.0, 0.0}, extent = 0.0;
};
SetSums set_sums(const FitPoints& p);

// sum a e e^T for e = (d - centre) * scale: xx, xy, xz, yy, yz, zz.
struct SpreadSums {
  double m[6] = {};
};
SpreadSums spread_sums(const FitPoints& p, const double centre[3], double scale);

// In the frame of the unit axes u, v, w (rows of `axes`): for e = (d - centre) * scale,
// x = e.u, y = e.v, z = e.w, the quadric's normal-equation sums
//   s: sum a x^i y^j for i + j <= 4 (1, x, y, xx, xy, yy, xxx, xxy, xyy, yyy, xxxx, xxxy, xxyy,
//      xyyy, yyyy),
//   t: sum a z x^i y^j for i + j <= 2 (z, zx, zy, zxx, zxy, zyy),
// and the largest x^2 + y^2.
struct HeightSums {
  double s[15] = {}, t[6] = {}, r2 = 0.0;
};
HeightSums height_sums(const FitPoints& p, const double centre[3], double scale, const double axes[9]);

// Over the points d of (dx, dy, dz) within r of `centre` (|e| < r for e = d - centre), with the
// weights a = (1 - |e|^2 / r^2)^2: their count, sum a, sum a e and sum a e e^T (xx, xy, xz, yy, yz,
// zz). The PCA of the points' normals (engine/point_normals.hpp).
struct BallScatter {
  double count = 0.0, w = 0.0, s[3] = {}, ss[6] = {};
};
BallScatter ball_scatter(std::span<const double> dx, std::span<const double> dy, std::span<const double> dz,
                         const double centre[3], double r);

// The normal weights' factors of a set (engine/fit.cpp): for point i's normal n = the float columns
// at at[i] and the query's unit normal nq, with u = ((1 - |n . nq|) inv_width)^2, the factor
// 1 / (1 + u (1 + u (1/2 + u / 6))), exp(-u) to the third order in the divisor (close to it where
// it matters, u < 1, for one division instead of exp); 1 where n is zero (no normal: no say).
// `at` and `factors` have one length.
void normal_factors(std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                    std::span<const std::uint32_t> at, const double nq[3], double inv_width,
                    std::span<double> factors);

}  // namespace lsproj::kernels
