#include "io/bspline.hpp"

#include "io/errors.hpp"

#include <cmath>
#include <fstream>
#include <iterator>

namespace lsproj::io {

BSplineCurve read_bspline(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open the curve file");
  const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path, "byte " + std::to_string(e.byte), "not valid JSON");
  }
  if (!j.is_object()) throw InputError(path, "", "a curve is a JSON object with degree, knots and control_points");
  auto need = [&](const char* key) -> const nlohmann::json& {
    if (!j.contains(key)) throw InputError(path, std::string("key '") + key + "'", "missing");
    return j[key];
  };
  BSplineCurve c;
  const auto& degree = need("degree");
  if (!degree.is_number_integer()) throw InputError(path, "key 'degree'", "must be an integer");
  c.degree = degree.get<int>();
  const auto& knots = need("knots");
  if (!knots.is_array()) throw InputError(path, "key 'knots'", "must be an array of numbers");
  for (std::size_t i = 0; i < knots.size(); ++i) {
    if (!knots[i].is_number()) throw InputError(path, "knots[" + std::to_string(i) + "]", "not a number");
    c.knots.push_back(knots[i].get<double>());
  }
  const auto& ctrl = need("control_points");
  if (!ctrl.is_array()) throw InputError(path, "key 'control_points'", "must be an array of [x, y, z] or [x, y]");
  for (std::size_t i = 0; i < ctrl.size(); ++i) {
    const auto& p = ctrl[i];
    const std::string at = "control_points[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() < 2 || p.size() > 3) throw InputError(path, at, "must be [x, y, z] or [x, y]");
    Vec3 v = Vec3::Zero();
    for (std::size_t a = 0; a < p.size(); ++a) {
      if (!p[a].is_number()) throw InputError(path, at, "coordinate " + std::to_string(a) + " is not a number");
      v[static_cast<Eigen::Index>(a)] = p[a].get<double>();
    }
    c.control.push_back(v);
  }
  if (j.contains("closed")) {
    if (!j["closed"].is_boolean()) throw InputError(path, "key 'closed'", "must be true or false");
    c.closed = j["closed"].get<bool>();
  }
  if (const std::string problem = c.check(); !problem.empty()) throw InputError(path, "", problem);
  return c;
}

nlohmann::ordered_json points_json(const std::vector<Vec3>& points) {
  auto a = nlohmann::ordered_json::array();
  for (const auto& p : points) a.push_back({p.x(), p.y(), p.z()});
  return a;
}

nlohmann::ordered_json bspline_json(const BSplineCurve& c) {
  return {{"degree", c.degree}, {"closed", c.closed}, {"knots", c.knots}, {"control_points", points_json(c.control)}};
}

}  // namespace lsproj::io
