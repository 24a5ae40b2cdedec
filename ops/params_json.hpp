// The parameters as resolved, as every report, plan and benchmark record writes them, and back.
#pragma once

#include "engine/params.hpp"

#include <nlohmann/json.hpp>

namespace lsproj {

using json = nlohmann::ordered_json;

json to_json(const EngineParams& params);
// Throws nlohmann::json::exception where a member is missing or of the wrong type.
EngineParams engine_params_from(const nlohmann::json& j);

}  // namespace lsproj
