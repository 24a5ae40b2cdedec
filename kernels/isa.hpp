// The vectorised kernels of one instruction set, as a table of functions: kernels/weights_isa.cpp
// is compiled once per instruction set and kernels/weights.cpp picks the widest the CPU runs.
#pragma once

#include "kernels/far_field.hpp"
#include "kernels/fit_sums.hpp"
#include "kernels/weights.hpp"

namespace lsproj::kernels {

// The fit's sums of one set (kernels/fit_sums_isa.cpp).
struct FitSumsTable {
  SetSums (*set_sums)(const FitPoints&);
  SpreadSums (*spread_sums)(const FitPoints&, const double*, double);
  HeightSums (*height_sums)(const FitPoints&, const double*, double, const double*);
  BallScatter (*ball_scatter)(std::span<const double>, std::span<const double>, std::span<const double>,
                              const double*, double);
  void (*normal_factors)(std::span<const float>, std::span<const float>, std::span<const float>,
                         std::span<const std::uint32_t>, const double*, double, std::span<double>);
};

struct KernelTable {
  const char* name;
  Nearest (*nearest_entry)(std::span<const double>, std::span<const double>, std::span<const double>,
                           const double*);
  void (*inverse_quartic_weights)(std::span<const double>, std::span<const double>, std::span<const double>,
                                  const double*, WeightScale, std::span<double>);
  Moments (*weighted_moments)(std::span<const double>, std::span<const double>, std::span<const double>,
                              std::span<const double>, const double*);
  Moments (*weighted_moments_at)(std::span<const double>, std::span<const double>, std::span<const double>,
                                 const double*, WeightScale, std::span<double>);
  SingleResult (*single_moments)(std::span<const float>, std::span<const float>, std::span<const float>,
                                 std::size_t, std::span<const SingleLeaf>, const SingleQuery&,
                                 std::span<std::uint32_t>, std::span<std::uint32_t>);
  NodeBoundTotals (*far_node_bounds)(std::span<const NodeRecord>, std::span<const std::uint32_t>,
                                     const FarQuery&, double, const NodeBoundColumns&);
  WeightCounts (*count_weights)(std::span<const double>, double, double);
  std::size_t (*keep_rows_in_range)(std::span<const double>, double, double, std::span<const KeptColumn>,
                                    const KeptPositions&);
  FitSumsTable fit;
};

// The far-node bounds of each set (kernels/far_field_isa.cpp), entered into its table.
NodeBoundTotals far_node_bounds_baseline(std::span<const NodeRecord>, std::span<const std::uint32_t>,
                                         const FarQuery&, double, const NodeBoundColumns&);
NodeBoundTotals far_node_bounds_avx2(std::span<const NodeRecord>, std::span<const std::uint32_t>,
                                     const FarQuery&, double, const NodeBoundColumns&);
NodeBoundTotals far_node_bounds_avx512(std::span<const NodeRecord>, std::span<const std::uint32_t>,
                                       const FarQuery&, double, const NodeBoundColumns&);

FitSumsTable fit_sums_table_baseline();
FitSumsTable fit_sums_table_avx2();
FitSumsTable fit_sums_table_avx512();

// One per compiled instruction set (LSPROJ_ISA_NAME of kernels/weights_isa.cpp).
KernelTable kernel_table_baseline();
#if LSPROJ_X86_ISAS
KernelTable kernel_table_avx2();
KernelTable kernel_table_avx512();
#endif

}  // namespace lsproj::kernels
