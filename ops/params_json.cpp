#include "ops/params_json.hpp"

namespace lsproj {

json to_json(const EngineParams& p) {
  return {{"h", p.h},
          {"eps", p.eps},
          {"max_iters", p.max_iters},
          {"min_support", p.min_support},
          {"fit", name_of(p.fit)},
          {"spacing", p.spacing},
          {"noise", p.noise},
          {"fit_scales", p.fit_scales},
          {"fit_residual", p.tuning.fit_residual},
          {"fit_h", p.tuning.fit_h},
          {"fit_core", p.tuning.fit_core},
          {"fit_whole_where_flat", p.tuning.fit_whole_where_flat},
          {"auto_scale", p.auto_scale},
          {"normal_radius", p.tuning.normal_radius},
          {"normal_bandwidth", p.tuning.normal_bandwidth}};
}

EngineParams engine_params_from(const nlohmann::json& j) {
  EngineParams p;
  p.h = j.at("h").get<double>();
  p.eps = j.at("eps").get<double>();
  p.max_iters = j.at("max_iters").get<int>();
  p.min_support = j.at("min_support").get<std::size_t>();
  p.fit = parse_fit(j.at("fit").get<std::string>()).value_or(Fit::quadric);
  p.spacing = j.at("spacing").get<double>();
  p.noise = j.at("noise").get<double>();
  p.fit_scales = j.at("fit_scales").get<int>();
  p.tuning.fit_residual = j.at("fit_residual").get<double>();
  p.tuning.fit_h = j.at("fit_h").get<double>();
  p.tuning.fit_core = j.at("fit_core").get<std::size_t>();
  p.tuning.fit_whole_where_flat = j.at("fit_whole_where_flat").get<bool>();
  p.auto_scale = j.at("auto_scale").get<bool>();
  p.tuning.normal_radius = j.at("normal_radius").get<double>();
  p.tuning.normal_bandwidth = j.at("normal_bandwidth").get<double>();
  return p;
}

}  // namespace lsproj
