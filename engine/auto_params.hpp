// The library's defaults resolved from the data: the support grows with the cloud's noise, which
// is estimated from the residuals of the quadric fit on a sample of the cloud (docs/fit.md). What
// the user gives explicitly (--scale, --scale-factor, --min-support) wins; the mean fit keeps the
// fixed defaults (h = 4 x spacing, m = 16).
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/index.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"

#include <cstddef>
#include <functional>

namespace lsproj {

// The support (min-support m) the rule gives for a noise of `noise_spacings` mean spacings.
std::size_t support_for_noise(double noise_spacings);

// The factor on h the rule gives past the largest support, for a noise estimate of
// `noise_spacings` (made with that support): 1 up to 2.1 spacings, then growing to 2 (a wider
// Gaussian weighs more of the points, which the heaviest noise needs).
double scale_widening_for_noise(double noise_spacings);

// The factor on the working set the rule gives below the largest support, for a noise estimate of
// `noise_spacings`: 1.5 at 0.25 spacings, falling linearly to 1 at none and from 0.5 on.
double set_growth_for_noise(double noise_spacings);

// The normal weights the rule gives for a noise estimate of `noise_spacings`: the radius of the
// points' normals in spacings (3 + 3x), the bandwidth in degrees (30 x within [10, 22.5]) and the
// factor on the fit's h that goes with it (1 up to 0.25 spacings, rising to 1.25 at 0.5), up to
// 1.25 spacings; none (zeros) above, and for a failed estimate. `flat_set`: the factor on a grown
// S_K and its core, whose whole is fitted first only where the normals agree (1.5 from 0.4 to 0.6
// spacings, falling to 1 at 0.3 and 0.7).
struct NormalWeightsRule {
  double radius_spacings = 0.0, bandwidth_degrees = 0.0, fit_widening = 1.0, flat_set = 1.0;
};
NormalWeightsRule normal_weights_for_noise(double noise_spacings);

// Resolves `params` against the cloud (index built over it): spacing, and, where the support is
// left automatic, the noise estimate and the support and h it calls for. Deterministic: the
// sample is strided in the cloud's order and projected by the scheduler.
// `release_cloud`, where given, drops the cloud's mapped pages (an out-of-core spill): it is called,
// with the index's release_pages(), every few dozen sample points, so that the sample's scattered
// reads do not gather the columns into the resident set.
EngineParams resolve(const Params& params, const CloudView& cloud, const SpatialIndex& index,
                     const RunOptions& run, const std::function<void()>& release_cloud = {});

}  // namespace lsproj
