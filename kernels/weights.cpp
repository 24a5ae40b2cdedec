#include "kernels/weights.hpp"

#include <algorithm>
#include <limits>

namespace lsproj::kernels {

WeightScale weight_scale(double d2_min, double h) {
  const double h2 = h * h;
  if (!(d2_min > h2)) return {1.0 / h2, 1.0};
  const double ratio = h2 / d2_min;
  return {1.0 / d2_min, ratio * ratio};
}

double min_squared_distance(std::span<const double> x, std::span<const double> y,
                            std::span<const double> z, const double q[3]) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    best = std::min(best, dx * dx + dy * dy + dz * dz);
  }
  return best;
}

void inverse_quartic_weights(std::span<const double> x, std::span<const double> y,
                             std::span<const double> z, const double q[3], WeightScale scale,
                             std::span<double> alpha) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    const double u = (dx * dx + dy * dy + dz * dz) * scale.inv_r2;
    alpha[i] = 1.0 / (scale.bias + u * u);
  }
}

Moments weighted_moments(std::span<const double> x, std::span<const double> y,
                         std::span<const double> z, std::span<const double> alpha,
                         const double q[3]) {
  Moments m;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double a = alpha[i];
    m.c0 += a;
    m.cx += a * (x[i] - q[0]);
    m.cy += a * (y[i] - q[1]);
    m.cz += a * (z[i] - q[2]);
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
