// The fit's sums for one instruction set (kernels/fit_sums.hpp), compiled once per set like
// kernels/weights_isa.cpp: element i goes into logical lane i % 8 whatever the register width, the
// lanes are combined in the one fixed tree, then the tail is added in order, and the file is
// compiled without contracted multiply-adds, so every set gives the same bits.
#include "kernels/fit_sums.hpp"
#include "kernels/isa.hpp"
#include "kernels/isa_unit.hpp"

#include <array>
#include <cmath>

#if LSPROJ_SIMD
#include <xsimd/xsimd.hpp>
#endif

namespace lsproj::kernels {

namespace this_isa {
namespace {  // internal linkage: each instruction set's copies stay apart

double larger(double a, double b) {
  return a < b ? b : a;
}
double magnitude(double a) {
  return std::abs(a);
}
double one_below(double d2, double r2) {
  return d2 < r2 ? 1.0 : 0.0;
}
#if LSPROJ_SIMD
using B = xsimd::batch<double>;
constexpr std::size_t W = B::size;
static_assert(kLanes % W == 0, "the logical lanes must be whole batches");
constexpr std::size_t K = kLanes / W;  // batches per 8 logical lanes
B larger(const B& a, const B& b) {
  return xsimd::select(a < b, b, a);  // the scalar rule, lane by lane
}
B magnitude(const B& a) {
  return xsimd::abs(a);
}
B one_below(const B& d2, const B& r2) {
  return xsimd::select(d2 < r2, B(1.0), B(0.0));
}
#endif

// (d - centre) * scale, in the value type of d (one point or a batch).
template <class T>
std::array<T, 3> centred(const T& dx, const T& dy, const T& dz, const double centre[3], double scale) {
  const T s(scale);
  return {(dx - T(centre[0])) * s, (dy - T(centre[1])) * s, (dz - T(centre[2])) * s};
}

// N sums, then M maxima of values >= 0, over the points: `add(acc, dx, dy, dz, a)` adds one point
// (or one batch of them) to the accumulators, with the value type of its arguments.
template <std::size_t N, std::size_t M, class Add>
std::array<double, N + M> lane_sums(const FitPoints& p, Add add) {
  constexpr std::size_t kCount = N + M;
  const std::size_t n = p.alpha.size(), whole = n / kLanes * kLanes;
  alignas(64) double lanes[kCount][kLanes];
  std::size_t i = 0;
#if LSPROJ_SIMD
  {
    std::array<B, kCount> acc[K];
    for (auto& a : acc) a.fill(B(0.0));
    for (; i < whole; i += kLanes)
      for (std::size_t k = 0; k < K; ++k) {
        const std::size_t at = i + k * W;
        add(acc[k], B::load_unaligned(p.dx.data() + at), B::load_unaligned(p.dy.data() + at),
            B::load_unaligned(p.dz.data() + at), B::load_unaligned(p.alpha.data() + at));
      }
    for (std::size_t k = 0; k < K; ++k)
      for (std::size_t j = 0; j < kCount; ++j) acc[k][j].store_aligned(&lanes[j][k * W]);
  }
#else
  {
    std::array<double, kCount> acc[kLanes] = {};
    for (; i < whole; i += kLanes)
      for (std::size_t l = 0; l < kLanes; ++l)
        add(acc[l], p.dx[i + l], p.dy[i + l], p.dz[i + l], p.alpha[i + l]);
    for (std::size_t l = 0; l < kLanes; ++l)
      for (std::size_t j = 0; j < kCount; ++j) lanes[j][l] = acc[l][j];
  }
#endif
  std::array<double, kCount> out{};
  for (std::size_t j = 0; j < N; ++j) out[j] = lane_sum(lanes[j]);
  for (std::size_t j = N; j < kCount; ++j)
    for (const double v : lanes[j]) out[j] = larger(out[j], v);
  for (; i < n; ++i) add(out, p.dx[i], p.dy[i], p.dz[i], p.alpha[i]);
  return out;
}

SetSums set_sums(const FitPoints& p) {
  const auto v = lane_sums<5, 1>(p, [](auto& acc, auto dx, auto dy, auto dz, auto a) {
    acc[0] += a;
    acc[1] += a * a;
    acc[2] += a * dx;
    acc[3] += a * dy;
    acc[4] += a * dz;
    acc[5] = larger(acc[5], larger(magnitude(dx), larger(magnitude(dy), magnitude(dz))));
  });
  return {v[0], v[1], {v[2], v[3], v[4]}, v[5]};
}

SpreadSums spread_sums(const FitPoints& p, const double centre[3], double scale) {
  const auto v = lane_sums<6, 0>(p, [&](auto& acc, auto dx, auto dy, auto dz, auto a) {
    using T = decltype(a);
    const auto [ex, ey, ez] = centred(dx, dy, dz, centre, scale);
    const T ax = a * ex, ay = a * ey;
    acc[0] += ax * ex;
    acc[1] += ax * ey;
    acc[2] += ax * ez;
    acc[3] += ay * ey;
    acc[4] += ay * ez;
    acc[5] += a * ez * ez;
  });
  SpreadSums out;
  for (int j = 0; j < 6; ++j) out.m[j] = v[j];
  return out;
}

HeightSums height_sums(const FitPoints& p, const double centre[3], double scale, const double axes[9]) {
  const auto v = lane_sums<21, 1>(p, [&](auto& acc, auto dx, auto dy, auto dz, auto a) {
    using T = decltype(a);
    const auto [ex, ey, ez] = centred(dx, dy, dz, centre, scale);
    const T x = ex * T(axes[0]) + ey * T(axes[1]) + ez * T(axes[2]);
    const T y = ex * T(axes[3]) + ey * T(axes[4]) + ez * T(axes[5]);
    const T z = ex * T(axes[6]) + ey * T(axes[7]) + ez * T(axes[8]);
    const T ax = a * x, ay = a * y, axx = ax * x, axy = ax * y, ayy = ay * y;
    const T axxx = axx * x, axxy = axx * y, axyy = axy * y, ayyy = ayy * y;
    acc[0] += a;
    acc[1] += ax;
    acc[2] += ay;
    acc[3] += axx;
    acc[4] += axy;
    acc[5] += ayy;
    acc[6] += axxx;
    acc[7] += axxy;
    acc[8] += axyy;
    acc[9] += ayyy;
    acc[10] += axxx * x;
    acc[11] += axxx * y;
    acc[12] += axxy * y;
    acc[13] += axyy * y;
    acc[14] += ayyy * y;
    const T az = a * z, azx = az * x, azy = az * y;
    acc[15] += az;
    acc[16] += azx;
    acc[17] += azy;
    acc[18] += azx * x;
    acc[19] += azx * y;
    acc[20] += azy * y;
    acc[21] = larger(acc[21], x * x + y * y);
  });
  HeightSums out;
  for (int j = 0; j < 15; ++j) out.s[j] = v[j];
  for (int j = 0; j < 6; ++j) out.t[j] = v[15 + j];
  out.r2 = v[21];
  return out;
}

BallScatter ball_scatter(std::span<const double> dx, std::span<const double> dy, std::span<const double> dz,
                         const double centre[3], double r) {
  const double r2 = r * r, inv_r2 = 1.0 / r2;
  // The weights' column is not read: lane_sums walks dz in its place.
  const auto v = lane_sums<11, 0>({dx, dy, dz, dz}, [&](auto& acc, auto x, auto y, auto z, auto) {
    using T = decltype(x);
    const auto [ex, ey, ez] = centred(x, y, z, centre, 1.0);
    const T d2 = ex * ex + ey * ey + ez * ez;
    const T inside = one_below(d2, T(r2));
    const T u = inside * (T(1.0) - d2 * T(inv_r2)), a = u * u;
    const T ax = a * ex, ay = a * ey;
    acc[0] += inside;
    acc[1] += a;
    acc[2] += ax;
    acc[3] += ay;
    acc[4] += a * ez;
    acc[5] += ax * ex;
    acc[6] += ax * ey;
    acc[7] += ax * ez;
    acc[8] += ay * ey;
    acc[9] += ay * ez;
    acc[10] += a * ez * ez;
  });
  BallScatter out;
  out.count = v[0];
  out.w = v[1];
  for (int j = 0; j < 3; ++j) out.s[j] = v[2 + j];
  for (int j = 0; j < 6; ++j) out.ss[j] = v[5 + j];
  return out;
}

// The factor for the dot product of a point's normal with the query's (one or a batch of them).
template <class T>
T normal_factor(const T& dot, double inv_width) {
  const T turn = (T(1.0) - magnitude(dot)) * T(inv_width), u = turn * turn;
  return T(1.0) / (T(1.0) + u * (T(1.0) + u * (T(0.5) + u * T(1.0 / 6.0))));
}

void normal_factors(std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                    std::span<const std::uint32_t> at, const double nq[3], double inv_width,
                    std::span<double> factors) {
  const std::size_t n = at.size();
  std::size_t i = 0;
#if LSPROJ_SIMD
  for (; i + W <= n; i += W) {  // the normals gathered one by one: AVX2's gathers are no faster
    alignas(64) double gx[W], gy[W], gz[W];
    for (std::size_t l = 0; l < W; ++l) {
      const std::uint32_t k = at[i + l];
      gx[l] = nx[k];
      gy[l] = ny[k];
      gz[l] = nz[k];
    }
    const B x = B::load_aligned(gx), y = B::load_aligned(gy), z = B::load_aligned(gz);
    const B dot = x * B(nq[0]) + y * B(nq[1]) + z * B(nq[2]);
    const auto none = (x == B(0.0)) & (y == B(0.0)) & (z == B(0.0));
    xsimd::select(none, B(1.0), normal_factor(dot, inv_width)).store_unaligned(factors.data() + i);
  }
#endif
  for (; i < n; ++i) {
    const std::uint32_t k = at[i];
    const double x = nx[k], y = ny[k], z = nz[k];
    const bool none = x == 0.0 && y == 0.0 && z == 0.0;
    factors[i] = none ? 1.0 : normal_factor(x * nq[0] + y * nq[1] + z * nq[2], inv_width);
  }
}

}  // namespace
}  // namespace this_isa

FitSumsTable LSPROJ_CONCAT(fit_sums_table_, LSPROJ_ISA_NAME)() {
  return {&this_isa::set_sums, &this_isa::spread_sums, &this_isa::height_sums, &this_isa::ball_scatter,
          &this_isa::normal_factors};
}

}  // namespace lsproj::kernels
