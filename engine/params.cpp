#include "engine/params.hpp"

#include <cmath>
#include <stdexcept>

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

ResolvedParams resolve(const Params& p, double spacing) {
  if (auto err = validate(p); !err.empty()) throw std::invalid_argument(err);
  ResolvedParams r;
  r.auto_scale = !p.scale.has_value();
  if (p.scale) {
    r.h = *p.scale;
  } else {
    r.spacing = spacing;
    r.h = (std::isfinite(spacing) && spacing > 0.0) ? p.scale_factor.value_or(kFixedScaleFactor) * spacing
                                                    : 1.0;
  }
  r.eps = p.eps ? *p.eps : p.eps_factor * r.h;
  r.max_iters = p.max_iters;
  r.min_support = p.min_support.value_or(kFixedMinSupport);
  r.fit = p.fit;
  r.fit_scales = p.fit == Fit::quadric ? p.fit_scales.value_or(1) : 1;
  return r;
}

}  // namespace lsproj
