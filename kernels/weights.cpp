#include "kernels/weights.hpp"

#include <algorithm>
#include <limits>

#if LSPROJ_SIMD
#include <xsimd/xsimd.hpp>
#endif

namespace lsproj::kernels {

// With LSPROJ_SIMD the loops run on xsimd batches of the widest instruction set the build targets,
// and a scalar tail; weights and distances are the same IEEE operations in either path, so every
// weight has the same bits. Only the order of the moment sums differs (lanes, then the tail).

WeightScale weight_scale(double d2_min, double h) {
  const double h2 = h * h;
  if (!(d2_min > h2)) return {1.0 / h2, 1.0};
  const double ratio = h2 / d2_min;
  return {1.0 / d2_min, ratio * ratio};
}

double min_squared_distance(std::span<const double> x, std::span<const double> y,
                            std::span<const double> z, const double q[3]) {
  double best = std::numeric_limits<double>::infinity();
  std::size_t i = 0;
#if LSPROJ_SIMD
  using B = xsimd::batch<double>;
  constexpr std::size_t W = B::size;
  if (x.size() >= W) {
    B vbest(best);
    const B qx(q[0]), qy(q[1]), qz(q[2]);
    for (; i + W <= x.size(); i += W) {
      const B dx = B::load_unaligned(x.data() + i) - qx, dy = B::load_unaligned(y.data() + i) - qy,
              dz = B::load_unaligned(z.data() + i) - qz;
      vbest = xsimd::min(vbest, dx * dx + dy * dy + dz * dz);
    }
    alignas(64) double lanes[W];
    vbest.store_aligned(lanes);
    for (double v : lanes) best = std::min(best, v);
  }
#endif
  for (; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    best = std::min(best, dx * dx + dy * dy + dz * dz);
  }
  return best;
}

void inverse_quartic_weights(std::span<const double> x, std::span<const double> y,
                             std::span<const double> z, const double q[3], WeightScale scale,
                             std::span<double> alpha) {
  std::size_t i = 0;
#if LSPROJ_SIMD
  using B = xsimd::batch<double>;
  constexpr std::size_t W = B::size;
  const B qx(q[0]), qy(q[1]), qz(q[2]), g(scale.inv_r2), bias(scale.bias), one(1.0);
  for (; i + W <= x.size(); i += W) {
    const B dx = B::load_unaligned(x.data() + i) - qx, dy = B::load_unaligned(y.data() + i) - qy,
            dz = B::load_unaligned(z.data() + i) - qz;
    const B u = (dx * dx + dy * dy + dz * dz) * g;
    (one / (bias + u * u)).store_unaligned(alpha.data() + i);
  }
#endif
  for (; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    const double u = (dx * dx + dy * dy + dz * dz) * scale.inv_r2;
    alpha[i] = 1.0 / (scale.bias + u * u);
  }
}

Moments weighted_moments(std::span<const double> x, std::span<const double> y,
                         std::span<const double> z, std::span<const double> alpha,
                         const double q[3]) {
  Moments m;
  std::size_t i = 0;
#if LSPROJ_SIMD
  using B = xsimd::batch<double>;
  constexpr std::size_t W = B::size;
  if (x.size() >= W) {
    const B qx(q[0]), qy(q[1]), qz(q[2]);
    B c0(0.0), cx(0.0), cy(0.0), cz(0.0), amax(0.0);
    for (; i + W <= x.size(); i += W) {
      const B a = B::load_unaligned(alpha.data() + i);
      c0 += a;
      cx += a * (B::load_unaligned(x.data() + i) - qx);
      cy += a * (B::load_unaligned(y.data() + i) - qy);
      cz += a * (B::load_unaligned(z.data() + i) - qz);
      amax = xsimd::max(amax, a);
    }
    m.c0 = xsimd::hadd(c0);
    m.cx = xsimd::hadd(cx);
    m.cy = xsimd::hadd(cy);
    m.cz = xsimd::hadd(cz);
    alignas(64) double lanes[W];
    amax.store_aligned(lanes);
    for (double v : lanes) m.alpha_max = std::max(m.alpha_max, v);
  }
#endif
  for (; i < x.size(); ++i) {
    const double a = alpha[i];
    m.c0 += a;
    m.cx += a * (x[i] - q[0]);
    m.cy += a * (y[i] - q[1]);
    m.cz += a * (z[i] - q[2]);
    m.alpha_max = std::max(m.alpha_max, a);
  }
  return m;
}

Moments weighted_moments_at(std::span<const double> x, std::span<const double> y,
                            std::span<const double> z, const double q[3], WeightScale scale) {
  Moments m;
  std::size_t i = 0;
#if LSPROJ_SIMD
  using B = xsimd::batch<double>;
  constexpr std::size_t W = B::size;
  if (x.size() >= W) {
    const B qx(q[0]), qy(q[1]), qz(q[2]), g(scale.inv_r2), bias(scale.bias), one(1.0);
    B c0(0.0), cx(0.0), cy(0.0), cz(0.0), amax(0.0);
    for (; i + W <= x.size(); i += W) {
      const B dx = B::load_unaligned(x.data() + i) - qx, dy = B::load_unaligned(y.data() + i) - qy,
              dz = B::load_unaligned(z.data() + i) - qz;
      const B u = (dx * dx + dy * dy + dz * dz) * g;
      const B a = one / (bias + u * u);
      c0 += a;
      cx += a * dx;
      cy += a * dy;
      cz += a * dz;
      amax = xsimd::max(amax, a);
    }
    m.c0 = xsimd::hadd(c0);
    m.cx = xsimd::hadd(cx);
    m.cy = xsimd::hadd(cy);
    m.cz = xsimd::hadd(cz);
    alignas(64) double lanes[W];
    amax.store_aligned(lanes);
    for (double v : lanes) m.alpha_max = std::max(m.alpha_max, v);
  }
#endif
  for (; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    const double u = (dx * dx + dy * dy + dz * dz) * scale.inv_r2;
    const double a = 1.0 / (scale.bias + u * u);
    m.c0 += a;
    m.cx += a * dx;
    m.cy += a * dy;
    m.cz += a * dz;
    m.alpha_max = std::max(m.alpha_max, a);
  }
  return m;
}

std::size_t keep_at_least(std::span<const double> x, std::span<const double> y,
                          std::span<const double> z, std::span<const double> alpha, double limit,
                          std::span<double> ox, std::span<double> oy, std::span<double> oz,
                          std::span<double> oalpha) {
  std::size_t k = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (alpha[i] >= limit) {
      ox[k] = x[i];
      oy[k] = y[i];
      oz[k] = z[i];
      oalpha[k] = alpha[i];
      ++k;
    }
  }
  return k;
}

std::size_t count_at_least(std::span<const double> alpha, double limit) {
  return static_cast<std::size_t>(
      std::count_if(alpha.begin(), alpha.end(), [limit](double a) { return a >= limit; }));
}

}  // namespace lsproj::kernels
