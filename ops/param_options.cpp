#include "ops/param_options.hpp"

#include <lsproj/errors.hpp>

#include <array>
#include <cmath>
#include <stdexcept>

namespace lsproj {

namespace {

constexpr std::array<ParamDoc, 9> kDocs = {{
    {"fit", "quadric|mean",
     "surface fitted to the final working set: a weighted height quadric, the point projected onto it "
     "(default), or the paper's weighted mean p*"},
    {"fit-scales", "N",
     "scales the quadric chooses from per point: h, h/sqrt(2), h/2, ..., the largest whose fit's "
     "residuals "
     "the cloud's noise explains (default 3; 1: the fit of the final working set's own weights)"},
    {"normal-weights", "on|off",
     "weigh the working set's points by their normals where the noise is low (default on: up to 1.25 "
     "spacings of estimated noise, with the automatic min-support)"},
    {"scale", "H|auto",
     "weight scale h in cloud units (default auto: the working set is the min-support nearest points, "
     "the quadric weighs them with 0.7 x the distance to the m-th nearest for the noise's support m)"},
    {"scale-factor", "F", "h = F x the median point spacing instead"},
    {"eps", "E", "convergence tolerance on t in cloud units (default 0: stop by min-support)"},
    {"max-iters", "K", "pass limit (default 100)"},
    {"min-support", "M",
     "stop before the working set drops below M points (0: never; default auto: 1.5 x 1.55 x the "
     "support for the cloud's estimated noise, 32 for a clean scan up to 512, up to 1.5 x more about "
     "0.25 spacings of noise, the fit falling back to its 0.8 x 1.55 x nearest where the whole set "
     "does not fit; at 512 1.1 x, growing with the fit's widening to 912 at 4 spacings of noise)"},
    {"preset", "paper", "h = 1, eps = 1e-4, 100 passes, no min-support, the mean (the paper exactly)"},
}};

std::string spell(std::string_view name, Spelling s) {
  std::string out(name);
  if (s == Spelling::cli) return "--" + out;
  for (char& c : out)
    if (c == '-') c = '_';
  return out;
}

}  // namespace

std::optional<double> parse_number(const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {}
  return std::nullopt;
}

std::string ParamDoc::spelled(Spelling s) const {
  return spell(name, s);
}

std::span<const ParamDoc> param_docs() {
  return kDocs;
}

const ParamDoc& param_doc(std::string_view name) {
  for (const ParamDoc& d : kDocs)
    if (d.name == name) return d;
  throw std::logic_error("no parameter named " + std::string(name));
}

std::vector<std::string> ParamOptions::given(Spelling s) const {
  std::vector<std::string> names;
  const auto note = [&](bool set, std::string_view name) {
    if (set) names.push_back(spell(name, s));
  };
  note(fit.has_value(), "fit");
  note(fit_scales.has_value(), "fit-scales");
  note(normal_weights.has_value(), "normal-weights");
  note(scale.has_value(), "scale");
  note(scale_factor.has_value(), "scale-factor");
  note(eps.has_value(), "eps");
  note(max_iters.has_value(), "max-iters");
  note(min_support.has_value(), "min-support");
  note(preset.has_value(), "preset");
  return names;
}

Params ParamOptions::params(Spelling s) const {
  Params p;
  if (preset) {
    if (*preset != "paper") throw UsageError("unknown preset '" + *preset + "' (known: paper)");
    p = Params::paper();
  }
  if (scale) {
    const auto h = parse_number(*scale);
    if (*scale == "auto")
      p.scale.reset();
    else if (h && std::isfinite(*h))
      p.scale = *h;
    else
      throw UsageError(spell("scale", s) + " expects a number or auto, got '" + *scale + "'");
  }
  if (eps) p.eps = *eps;
  if (max_iters) {
    if (*max_iters < 1) throw UsageError(spell("max-iters", s) + " expects an integer >= 1");
    p.max_iters = *max_iters;
  }
  if (min_support) p.min_support = *min_support;
  if (scale_factor) p.scale_factor = *scale_factor;
  if (fit_scales) {
    if (*fit_scales < 0) throw UsageError(spell("fit-scales", s) + " expects a non-negative integer");
    p.fit_scales = std::min(*fit_scales, 1000);
  }
  if (normal_weights) {
    if (*normal_weights != "on" && *normal_weights != "off")
      throw UsageError(spell("normal-weights", s) + " expects on or off, not '" + *normal_weights + "'");
    p.normal_weights = *normal_weights == "on";
  }
  if (fit) {
    const auto f = parse_fit(*fit);
    if (!f) throw UsageError("unknown fit '" + *fit + "' (known: quadric, mean)");
    p.fit = *f;
  }
  if (auto err = validate(p); !err.empty()) throw UsageError(err);
  return p;
}

}  // namespace lsproj
