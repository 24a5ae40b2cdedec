// Direct evaluation of PointLSP (spec §4) and of directed projection (spec §2): the plain, exact
// oracle every fast path is tested against. One query at a time; the scheduler runs many.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/projection.hpp>
#include "engine/fit.hpp"
#include "engine/params.hpp"
#include "kernels/weights.hpp"

#include <cstdint>
#include <optional>
#include <vector>

namespace lsproj {

// One pass of PointLSP as it happened: for tests and for walking an example through spec §4.
struct PassTrace {
  std::uint32_t K = 0;
  std::size_t set_size = 0;  // |S| the pass computed on
  double t = 0.0;            // t* of the pass
  double alpha_limit = 0.0;  // alpha_lim of the pass (0 when it stopped before computing it)
  std::size_t kept = 0;      // |S'|
};

// Reusable per-thread buffers of the direct evaluation (no allocation once they are large enough).
struct DirectScratch {
  std::vector<double> x, y, z, alpha;
  std::vector<double> dx, dy, dz;           // the returned set's offsets from q, for the fit
  std::vector<std::uint32_t> at;            // the set's positions in the cloud (the fit's normals)
  PointNormals normals;                     // the cloud's, where the fit weighs by them
  std::vector<double> fit_weights;          // the fit's weights at its smaller scales
  std::vector<double> heaviest;             // pass 1's weights, where min-support picks the m heaviest
  std::vector<PassTrace>* trace = nullptr;  // when set, every pass is appended to it
};

// alpha_lim of spec Eq. 16 for pass K, never above alpha_max (rounding could otherwise drop every
// point of the set when the divisor is 1).
double alpha_limit(std::uint32_t K, double alpha_mean, double alpha_max);

// p*, n and t* of one pass from its moments (c relative to q): LSP when dir is null (n = m / |m|,
// zero where m = 0), DP along the unit vector *dir otherwise. Shared by both evaluations.
void pass_result(const kernels::Moments& moments, const Vec3& q, const Vec3* dir, Projection& out);
// Replaces the pass's mean result in `out` by the projection onto the surface prm.fit makes of the
// returned set S_K, at the scale chosen for the point (engine/fit.hpp; nothing for Fit::mean), with
// `weights` as scratch and the cloud's `normals` for the normal weights where prm asks for them
// (the set's positions index them). Shared by both evaluations.
void fit_result(const EngineParams& prm, const FitSet& set, const Vec3& q, const Vec3* dir,
                const PointNormals& normals, std::vector<double>& weights, Projection& out);
// The t that pass_result stores (the same bits), without the point and direction: the passes
// before the returned one only need it.
double pass_t(const kernels::Moments& moments, const Vec3* dir);

// PointLSP of query q onto the cloud, evaluated directly (pass 1 over every point).
Projection project_lsp_direct(const CloudView& cloud, const Vec3& q, const EngineParams& params,
                              DirectScratch& scratch);

// Directed projection along `direction` (any non-zero vector; it is normalised, so t is a signed
// distance): the same iteration as PointLSP with the direction held fixed, t(n) = m . n. With
// max_iters = 1 it is spec §2's single formula over the whole cloud.
Projection project_dp_direct(const CloudView& cloud, const Vec3& q, const Vec3& direction,
                             const EngineParams& params, DirectScratch& scratch);

}  // namespace lsproj
