#include "kernels/weights.hpp"

#include "kernels/isa.hpp"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>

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

const KernelTable& table() { return *active().load(std::memory_order_relaxed); }

}  // namespace

std::vector<std::string> kernel_isas() {
  std::vector<std::string> names;
  for (const auto& t : available()) names.emplace_back(t.name);
  return names;
}

const char* kernel_isa() { return table().name; }

bool use_kernel_isa(const std::string& name) {
  for (const auto& t : available())
    if (name == t.name) {
      active().store(&t);
      return true;
    }
  return false;
}

double min_squared_distance(std::span<const double> x, std::span<const double> y, std::span<const double> z, const double q[3]) {
  return table().min_squared_distance(x, y, z, q);
}

void inverse_quartic_weights(std::span<const double> x, std::span<const double> y, std::span<const double> z, const double q[3],
                             WeightScale scale, std::span<double> alpha) {
  table().inverse_quartic_weights(x, y, z, q, scale, alpha);
}

Moments weighted_moments(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                         std::span<const double> alpha, const double q[3]) {
  return table().weighted_moments(x, y, z, alpha, q);
}

Moments weighted_moments_at(std::span<const double> x, std::span<const double> y, std::span<const double> z, const double q[3],
                            WeightScale scale) {
  return table().weighted_moments_at(x, y, z, q, scale);
}

NodeBoundTotals far_node_bounds(std::span<const NodeRecord> records, std::span<const std::uint32_t> nodes, const FarQuery& query,
                                double r2, const NodeBoundColumns& out) {
  return table().far_node_bounds(records, nodes, query, r2, out);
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
