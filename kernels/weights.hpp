// Weight and moment kernels of least-squares projection (spec §1): pure functions over spans of
// structure-of-arrays coordinates. No I/O, no threads, no allocation; the scheduler owns parallelism.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace lsproj::kernels {

// The weight of spec Eq. 15, alpha_i = 1 / (1 + (d_i / h)^4), multiplied by one positive constant per
// query: alpha'_i = 1 / (bias + (d_i^2 * inv_r2)^2). PointLSP only uses ratios of weights (c / c0,
// alpha_mean, alpha_max and alpha_lim all scale together), so the constant changes no decision. It
// keeps queries far from the cloud (d / h > 1e77) from underflowing every weight to zero.
struct WeightScale {
  double inv_r2 = 1.0;  // 1 / r^2, where r = max(h, distance to the nearest point)
  double bias = 1.0;    // (h^2 / r^2)^2; 1 when r = h, which is then exactly Eq. 15
};

// Bounds on the kernel's third and fourth directional derivatives, for the far-field Taylor
// remainders. In units x = (p_i - q) / r, alpha(x) = 1 / (bias + |x|^4); for |x| >= rho with
// rho^4 >= 10 bias and unit u:
//   |d^3/dt^3 alpha(x + t u)| <= kThirdDerivativeWeight rho^-7,
//   |d^3/dt^3 (alpha x)(x + t u)| <= kThirdDerivativeMoment rho^-6,
//   |d^4/dt^4 alpha(x + t u)| <= kFourthDerivativeWeight rho^-8,
//   |d^4/dt^4 (alpha x)(x + t u)| <= kFourthDerivativeMoment rho^-7   (lengths of vectors).
// All are scale-free (x -> bias^(1/4) z maps bias to 1). Their suprema are the limits of the pure
// power |x|^-4 along the radius, 120, 60, 840 and 360: tests/kernels scans rho and the angle of u.
inline constexpr double kThirdDerivativeWeight = 128.0, kThirdDerivativeMoment = 64.0;
inline constexpr double kFourthDerivativeWeight = 896.0, kFourthDerivativeMoment = 384.0;

// The scale for a query whose nearest cloud point lies at squared distance d2_min, for scale h.
WeightScale weight_scale(double d2_min, double h);

// Weighted sums over a working set, with coordinates taken relative to the query q so that
// georeferenced clouds (offsets of 1e6) keep their precision: c = sum alpha_i (p_i - q).
struct Moments {
  double c0 = 0.0;
  double cx = 0.0, cy = 0.0, cz = 0.0;
  double alpha_max = 0.0;
};

// The point of (x, y, z) nearest to q: its squared distance (+inf for an empty span) and its index,
// the first of equals (0 where no distance is below +inf; the size for an empty span).
struct Nearest {
  double d2;
  std::size_t index;
};
Nearest nearest_entry(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                      const double q[3]);
// The smallest squared distance from q to the points: nearest_entry's.
double min_squared_distance(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            const double q[3]);

// alpha[i] = weight of point i for query q. All spans have the same length.
void inverse_quartic_weights(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                             const double q[3], WeightScale scale, std::span<double> alpha);

// c0, c (relative to q) and alpha_max over the points, summed in index order.
Moments weighted_moments(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                         std::span<const double> alpha, const double q[3]);

// c0 and c for query q with the weights computed on the fly: the same operations in the same order
// as inverse_quartic_weights then weighted_moments, so the same bits, in one pass. The weights are
// stored into `alpha` when it is given (as long as x). alpha_max is not computed (0): the callers
// (pass 1's sums) take it from the nearest point.
Moments weighted_moments_at(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            const double q[3], WeightScale scale, std::span<double> alpha = {});

// Single-precision sums for bounds only: pass 1 (engine/fast_lsp) weighs the leaves beyond the
// gathered ball with them, at half the cost; single_moments_bound says how far they may be off.
// Points are float offsets from their leaf's anchor, scaled by a power of two (engine/index), each
// leaf padded to `length` entries (a multiple of kSingleLanes) with kSinglePad, whose weight is +0.
inline constexpr std::size_t kSingleLanes = 16;
inline constexpr float kSinglePad = 1e30f;
struct SingleLeaf {
  double lo[3], hi[3];  // the leaf's box
  double anchor[3];     // the point its offsets are taken from
  double extent2;       // bounds every |p - anchor|^2
  std::uint32_t begin;  // its first entry in the float columns
  std::uint32_t node;   // its node id (reported back)
};
// The query: its point, the squared radius of its ball (leaves reaching into it are not summed),
// its weight scale in double, the columns' scale and the weights' terms in scaled units, in float.
struct SingleQuery {
  double q[3];
  double r2;
  WeightScale scale;
  double column_scale;
  float inv_r2, bias;  // inv_r2 / column_scale^2 and bias
};
// What was summed: c0 and c (scaled units), how many leaves, the largest extent^2 / dmin^2 and the
// farthest |p_a - q| per axis among them (for single_moments_bound).
struct SingleResult {
  Moments m;
  std::size_t summed = 0, others = 0;
  double ratio2 = 0.0, reach[3] = {0.0, 0.0, 0.0};
};

// Sums the leaves whose box lies beyond the ball (box_min_squared_distance > r2, computed as
// engine/index computes it) and where the bound's analysis holds (u = |d|^2 inv_r2 <= 1e18, scaled
// offsets below 1e15), with the weights 1 / (bias + (|d|^2 inv_r2)^2) of the scaled offsets
// d = offset + fl32((anchor - q) scale) in float: 16 logical lanes, each leaf summed apart and then
// added to the totals, combined in double in one fixed tree (the same bits on every set). The
// summed leaves' node ids go to `summed`, the others' to `others` (both as long as `leaves`).
SingleResult single_moments(std::span<const float> x, std::span<const float> y, std::span<const float> z,
                            std::size_t length, std::span<const SingleLeaf> leaves, const SingleQuery& query,
                            std::span<std::uint32_t> summed, std::span<std::uint32_t> others);

// The error of single_moments against the exact sums C0 = sum alpha_i, C = sum alpha_i (p_i - q)
// (exact weights at the points' double coordinates), for `count` summed leaves of `length` entries
// whose points lie at least `1 / ratio` leaf extents from q (ratio = sqrt(SingleResult::ratio2)),
// every weight's u = |d|^2 inv_r2 within [3, 1e18], inv_r2 and bias normal floats:
//   C0 within c0 (1 -+ c0_rel);   |C_a - c_a| <= C0_hi (moment_rel R_a + position R) + absolute,
// with R_a = SingleResult::reach[a] bounding every |d_a| and R = |(R_x, R_y, R_z)|
// (kernels/weights.cpp derives it).
struct SingleBound {
  double c0_rel, moment_rel, position, absolute;
};
SingleBound single_moments_bound(std::size_t length, std::size_t count, double ratio);

// The vectorised kernels exist once per instruction set (baseline, and on x86-64 avx2 and
// avx512); the widest this CPU runs is used unless LSPROJ_KERNELS names another. All give the
// same bits: they sum in the same 8 lanes with the same operations (kernels/weights_isa.cpp).
std::vector<std::string> kernel_isas();        // the sets this CPU runs, widest first
const char* kernel_isa();                      // the set in use
bool use_kernel_isa(const std::string& name);  // false (and no change) when this CPU lacks it

// The open end of a key range (lo = -kUnbounded keeps every key below hi, hi = kUnbounded every key
// from lo), and the bounds of strict comparisons: key > x is key >= just_above(x), and key >= x is
// key > just_below(x).
inline constexpr double kUnbounded = std::numeric_limits<double>::infinity();
inline double just_above(double x) {
  return std::nextafter(x, kUnbounded);
}
inline double just_below(double x) {
  return std::nextafter(x, -kUnbounded);
}

// Compaction: the rows i with lo <= key[i] < hi, in order, to the front of the outputs, in one
// pass: each column's entries, and where `positions.out` is given, the rows' positions
// (positions.at[i], or positions.first + i where `at` is empty). Each output must hold every kept
// entry (key.size() entries always do); the entries after them, up to its size, may be written. An
// output may be its column's input itself, and the key one of the columns. Returns how many were
// kept. Vectorised on avx2 (permutes) and avx512 (compresses), the mask taken once a batch for
// every column; a selection, so every instruction set keeps the same entries.
struct KeptColumn {
  std::span<const double> in;
  std::span<double> out;
};
struct KeptPositions {
  std::span<const std::uint32_t> at;
  std::uint32_t first = 0;
  std::span<std::uint32_t> out;
};
std::size_t keep_rows_in_range(std::span<const double> key, double lo, double hi,
                               std::span<const KeptColumn> columns, const KeptPositions& positions = {});
// One column's rows in range: keep_rows_in_range of {values, out}.
std::size_t keep_in_range(std::span<const double> key, double lo, double hi, std::span<const double> values,
                          std::span<double> out);

// A set's entries with alpha >= limit (ties kept): its columns (x, y, z) and weights with their
// positions at[i] (i where `at` is empty), in order, to the front of the outputs, which may be the
// inputs themselves and must hold every kept entry (keep_rows_in_range). Returns how many were kept.
std::size_t keep_at_least(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                          std::span<const double> alpha, std::span<const std::uint32_t> at, double limit,
                          std::span<double> ox, std::span<double> oy, std::span<double> oz,
                          std::span<double> oalpha, std::span<std::uint32_t> oat);

// Number of entries with alpha >= limit.
std::size_t count_at_least(std::span<const double> alpha, double limit);

// Numbers of entries with alpha >= at_least and with alpha > above, in one pass.
struct WeightCounts {
  std::size_t at_least = 0, above = 0;
};
WeightCounts count_weights(std::span<const double> alpha, double at_least, double above);

}  // namespace lsproj::kernels
