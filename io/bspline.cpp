#include "io/bspline.hpp"

#include <lsproj/errors.hpp>
#include "io/byte_reader.hpp"

#include <cmath>

namespace lsproj::io {

namespace {

constexpr std::uint64_t kMaxJsonBytes = std::uint64_t{16} << 20;
constexpr int kMaxJsonDepth = 8;  // a curve nests three deep: object, control_points, point

nlohmann::json parse_json(const std::string& path) {
  std::vector<std::uint8_t> text;
  ByteReader(path).read_to_end(text, kMaxJsonBytes, "the curve file");
  // Each container nesting costs the parser and the destructor stack; a curve needs three.
  const auto depth_limit = [&](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxJsonDepth)
      throw InputError(path, "", "JSON nested deeper than the limit of " + std::to_string(kMaxJsonDepth));
    return true;
  };
  try {
    return nlohmann::json::parse(text.begin(), text.end(), depth_limit);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path, "byte " + std::to_string(e.byte), "not valid JSON");
  } catch (const nlohmann::json::out_of_range& e) {
    throw InputError(path, "", std::string("a number out of the range of a double (") + e.what() + ")");
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "", std::string("bad JSON (") + e.what() + ")");
  }
}

}  // namespace

BSplineCurve read_bspline(const std::string& path) {
  const nlohmann::json j = parse_json(path);
  if (!j.is_object())
    throw InputError(path, "", "a curve is a JSON object with degree, knots and control_points");
  auto need = [&](const char* key) -> const nlohmann::json& {
    if (!j.contains(key)) throw InputError(path, std::string("key '") + key + "'", "missing");
    return j[key];
  };
  BSplineCurve c;
  const auto& degree = need("degree");
  if (!degree.is_number_integer()) throw InputError(path, "key 'degree'", "must be an integer");
  if (const auto d = degree.get<std::int64_t>(); d < 1 || d > 10)
    throw InputError(path, "key 'degree'", "must be 1..10");
  c.degree = degree.get<int>();
  const auto& knots = need("knots");
  if (!knots.is_array()) throw InputError(path, "key 'knots'", "must be an array of numbers");
  for (std::size_t i = 0; i < knots.size(); ++i) {
    if (!knots[i].is_number()) throw InputError(path, "knots[" + std::to_string(i) + "]", "not a number");
    c.knots.push_back(knots[i].get<double>());
  }
  const auto& ctrl = need("control_points");
  if (!ctrl.is_array())
    throw InputError(path, "key 'control_points'", "must be an array of [x, y, z] or [x, y]");
  for (std::size_t i = 0; i < ctrl.size(); ++i) {
    const auto& p = ctrl[i];
    const std::string at = "control_points[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() < 2 || p.size() > 3)
      throw InputError(path, at, "must be [x, y, z] or [x, y]");
    Vec3 v = Vec3::Zero();
    for (std::size_t a = 0; a < p.size(); ++a) {
      if (!p[a].is_number())
        throw InputError(path, at, "coordinate " + std::to_string(a) + " is not a number");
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
  return {{"degree", c.degree},
          {"closed", c.closed},
          {"knots", c.knots},
          {"control_points", points_json(c.control)}};
}

}  // namespace lsproj::io
