// The public parameters' own rules (<lsproj/params.hpp>): the paper's preset and the checks of
// each value. Their resolution against a cloud is the engine's (engine/params.cpp).
#include <lsproj/params.hpp>

#include <cmath>
#include <string>

namespace lsproj {

Params Params::paper() {
  Params p;
  p.scale = 1.0;
  p.eps = 1e-4;
  p.max_iters = 100;
  p.min_support = 0;
  p.fit = Fit::mean;
  return p;
}

std::string validate(const Params& p) {
  if (p.scale && !(std::isfinite(*p.scale) && *p.scale > 0.0)) return "scale must be a finite number > 0";
  if (p.scale_factor && !(std::isfinite(*p.scale_factor) && *p.scale_factor > 0.0))
    return "scale factor must be a finite number > 0";
  if (p.eps && !(std::isfinite(*p.eps) && *p.eps >= 0.0)) return "eps must be a finite number >= 0";
  if (!(std::isfinite(p.eps_factor) && p.eps_factor >= 0.0)) return "eps factor must be a finite number >= 0";
  if (p.max_iters < 1) return "max-iters must be >= 1";
  if (p.fit_scales && (*p.fit_scales < 1 || *p.fit_scales > kMaxFitScales))
    return "fit scales must be 1 to " + std::to_string(kMaxFitScales);
  return {};
}

}  // namespace lsproj
