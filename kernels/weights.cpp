#include "kernels/weights.hpp"

#include "kernels/isa.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace lsproj::kernels {

WeightScale weight_scale(double d2_min, double h) {
  const double h2 = h * h;
  if (!(d2_min > h2)) return {1.0 / h2, 1.0};
  const double ratio = h2 / d2_min;
  return {1.0 / d2_min, ratio * ratio};
}

namespace {

// The instruction sets this CPU runs, widest first; kernel_tables()[0] is the one used by default.
std::vector<KernelTable> kernel_tables() {
  std::vector<KernelTable> tables;
#if LSPROJ_X86_ISAS
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) tables.push_back(kernel_table_avx512());
  if (__builtin_cpu_supports("avx2")) tables.push_back(kernel_table_avx2());
#endif
  tables.push_back(kernel_table_baseline());
  return tables;
}

const std::vector<KernelTable>& available() {
  static const std::vector<KernelTable> tables = kernel_tables();
  return tables;
}

// LSPROJ_KERNELS=<name> in the environment picks a set (for profiling); otherwise the widest.
const KernelTable* initial() {
  if (const char* want = std::getenv("LSPROJ_KERNELS"))
    for (const auto& t : available())
      if (std::strcmp(t.name, want) == 0) return &t;
  return &available().front();
}

std::atomic<const KernelTable*>& active() {
  static std::atomic<const KernelTable*> table{initial()};
  return table;
}

const KernelTable& table() {
  return *active().load(std::memory_order_relaxed);
}

}  // namespace

std::vector<std::string> kernel_isas() {
  std::vector<std::string> names;
  for (const auto& t : available()) names.emplace_back(t.name);
  return names;
}

const char* kernel_isa() {
  return table().name;
}

bool use_kernel_isa(const std::string& name) {
  for (const auto& t : available())
    if (name == t.name) {
      active().store(&t);
      return true;
    }
  return false;
}

Nearest nearest_entry(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                      const double q[3]) {
  return table().nearest_entry(x, y, z, q);
}

double min_squared_distance(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            const double q[3]) {
  return nearest_entry(x, y, z, q).d2;
}

void inverse_quartic_weights(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                             const double q[3], WeightScale scale, std::span<double> alpha) {
  table().inverse_quartic_weights(x, y, z, q, scale, alpha);
}

Moments weighted_moments(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                         std::span<const double> alpha, const double q[3]) {
  return table().weighted_moments(x, y, z, alpha, q);
}

Moments weighted_moments_at(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            const double q[3], WeightScale scale, std::span<double> alpha) {
  return table().weighted_moments_at(x, y, z, q, scale, alpha);
}

SingleResult single_moments(std::span<const float> x, std::span<const float> y, std::span<const float> z,
                            std::size_t length, std::span<const SingleLeaf> leaves, const SingleQuery& query,
                            std::span<std::uint32_t> summed, std::span<std::uint32_t> others) {
  return table().single_moments(x, y, z, length, leaves, query, summed, others);
}

// u_f = 2^-24 and u_d = 2^-53 the units of float and double rounding, gamma_n(u) = n u / (1 - n u).
// A point's computed offset d~ = fl(p_s + a) (p_s = fl32(fl64(p - anchor) s), a = fl32(fl64(anchor - q) s),
// s a power of two) is off by |e| <= 2.0001 (u_f + u_d)(H + A) + 2e-44 (subnormals), A = |anchor - q| <= |d|
// + H, so eps = |e| / |d| <= 2.0001 (u_f + u_d)(1 + 2 ratio) + 1e-28 (|d| >= sqrt(3 / inv_r2) >= 1.7e-15).
// |grad ln alpha| = 4 sqrt(k) s^3 / (bias + s^4) <= 4 / |d| for every bias (s = |d| sqrt(k)), so
// alpha(d~) = alpha(d) (1 + rho_pos), rho_pos <= expm1(4 eps / (1 - eps)); evaluating alpha(d~) in
// float is 13 roundings (gamma_14 covers them and the reciprocal's; underflowed squares add below 1e-12):
// rho. A leaf's lanes add m = length / 16 terms, the totals `count` leaves: c0 (positive) is within gamma_{m
// + count}, c within gamma_{m + count + 1} of the sum of |terms| (products included); the double tree adds <
// 1e-12. Then c0 = C0 (1 + rho)(1 + gamma) at worst, and per axis
//   |c_a - C_a| <= sum |w~ - alpha||d~_a| + alpha |e_a| + gamma' sum |w~ d~_a|
//             <= C0 ((rho + gamma' (1 + rho)) (R_a + eps R) + eps R),
// with products that underflow off by at most 1.5e-45 each (absolute, per entry).
SingleBound single_moments_bound(std::size_t length, std::size_t count, double ratio) {
  const double uf = 0x1p-24, ud = 0x1p-53;
  auto gamma = [uf](double n) { return n * uf / (1.0 - n * uf); };
  const double eps = 2.0001 * (uf + ud) * (1.0 + 2.0 * ratio) + 1e-28;
  const double rho_pos = std::expm1(4.0 * eps / (1.0 - eps)), rho_eval = gamma(14.0) + 1e-12;
  const double rho = (1.0 + rho_pos) * (1.0 + rho_eval) - 1.0;
  const double m = static_cast<double>(length / kSingleLanes), n = static_cast<double>(count);
  const double g0 = gamma(m + n) + 1e-12, g1 = gamma(m + n + 1.0) + 1e-12;
  const double tau = (1.0 + rho) * (1.0 + g0) - 1.0;
  SingleBound b;
  b.c0_rel = tau / (1.0 - tau);
  b.moment_rel = rho + g1 * (1.0 + rho);
  b.position = eps * (1.0 + b.moment_rel);
  b.absolute = 1.5e-45 * static_cast<double>(length) * n;
  return b;
}

SetSums set_sums(const FitPoints& p) {
  return table().fit.set_sums(p);
}

BallScatter ball_scatter(std::span<const double> dx, std::span<const double> dy, std::span<const double> dz,
                         const double centre[3], double r) {
  return table().fit.ball_scatter(dx, dy, dz, centre, r);
}

SpreadSums spread_sums(const FitPoints& p, const double centre[3], double scale) {
  return table().fit.spread_sums(p, centre, scale);
}

HeightSums height_sums(const FitPoints& p, const double centre[3], double scale, const double axes[9]) {
  return table().fit.height_sums(p, centre, scale, axes);
}

void normal_factors(std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                    std::span<const std::uint32_t> at, const double nq[3], double inv_width,
                    std::span<double> factors) {
  table().fit.normal_factors(nx, ny, nz, at, nq, inv_width, factors);
}

NodeBoundTotals far_node_bounds(std::span<const NodeRecord> records, std::span<const std::uint32_t> nodes,
                                const FarQuery& query, double r2, const NodeBoundColumns& out) {
  return table().far_node_bounds(records, nodes, query, r2, out);
}

std::size_t keep_rows_in_range(std::span<const double> key, double lo, double hi,
                               std::span<const KeptColumn> columns, const KeptPositions& positions) {
  return table().keep_rows_in_range(key, lo, hi, columns, positions);
}

std::size_t keep_in_range(std::span<const double> key, double lo, double hi, std::span<const double> values,
                          std::span<double> out) {
  const KeptColumn column[] = {{values, out}};
  return keep_rows_in_range(key, lo, hi, column);
}

std::size_t keep_at_least(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                          std::span<const double> alpha, std::span<const std::uint32_t> at, double limit,
                          std::span<double> ox, std::span<double> oy, std::span<double> oz,
                          std::span<double> oalpha, std::span<std::uint32_t> oat) {
  const KeptColumn columns[] = {{x, ox}, {y, oy}, {z, oz}, {alpha, oalpha}};
  return keep_rows_in_range(alpha, limit, kUnbounded, columns, {at, 0, oat});  // weights are finite
}

std::size_t count_at_least(std::span<const double> alpha, double limit) {
  return table().count_weights(alpha, limit, kUnbounded).at_least;
}

WeightCounts count_weights(std::span<const double> alpha, double at_least, double above) {
  return table().count_weights(alpha, at_least, above);
}

}  // namespace lsproj::kernels
