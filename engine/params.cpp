#include "engine/params.hpp"

#include <cmath>
#include <stdexcept>

namespace lsproj {

EngineParams resolve(const Params& p, double spacing) {
  if (auto err = validate(p); !err.empty()) throw std::invalid_argument(err);
  EngineParams r;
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
