#include "ops/params_json.hpp"

namespace lsproj {

json to_json(const ResolvedParams& p) {
  return {{"h", p.h},
          {"eps", p.eps},
          {"max_iters", p.max_iters},
          {"min_support", p.min_support},
          {"fit", name_of(p.fit)},
          {"spacing", p.spacing},
          {"noise", p.noise},
          {"fit_scales", p.fit_scales},
          {"fit_residual", p.fit_residual},
          {"fit_h", p.fit_h},
          {"fit_core", p.fit_core},
          {"fit_whole_where_flat", p.fit_whole_where_flat},
          {"auto_scale", p.auto_scale},
          {"normal_radius", p.normal_radius},
          {"normal_bandwidth", p.normal_bandwidth}};
}

ResolvedParams resolved_params_from(const nlohmann::json& j) {
  ResolvedParams p;
  p.h = j.at("h").get<double>();
  p.eps = j.at("eps").get<double>();
  p.max_iters = j.at("max_iters").get<int>();
  p.min_support = j.at("min_support").get<std::size_t>();
  p.fit = parse_fit(j.at("fit").get<std::string>()).value_or(Fit::quadric);
  p.spacing = j.at("spacing").get<double>();
  p.noise = j.at("noise").get<double>();
  p.fit_scales = j.at("fit_scales").get<int>();
  p.fit_residual = j.at("fit_residual").get<double>();
  p.fit_h = j.at("fit_h").get<double>();
  p.fit_core = j.at("fit_core").get<std::size_t>();
  p.fit_whole_where_flat = j.at("fit_whole_where_flat").get<bool>();
  p.auto_scale = j.at("auto_scale").get<bool>();
  p.normal_radius = j.at("normal_radius").get<double>();
  p.normal_bandwidth = j.at("normal_bandwidth").get<double>();
  return p;
}

}  // namespace lsproj
