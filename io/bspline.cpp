#include "io/bspline.hpp"

#include <lsproj/errors.hpp>
#include "io/byte_reader.hpp"

#include <cmath>

namespace lsproj::io {

namespace {

constexpr std::uint64_t kMaxJsonBytes = std::uint64_t{16} << 20;
constexpr int kMaxJsonDepth = 8;  // a curve nests three deep (object, control_points, point), a surface four

nlohmann::json parse_json(const std::string& path) {
  std::vector<std::uint8_t> text;
  ByteReader(path).read_to_end(text, kMaxJsonBytes, "the B-spline file");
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

nlohmann::ordered_json surface_json(const BSplineSurface& s) {
  auto rows = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < s.count_u; ++i)
    rows.push_back(
        points_json(std::vector<Vec3>(s.control.begin() + static_cast<std::ptrdiff_t>(i * s.count_v),
                                      s.control.begin() + static_cast<std::ptrdiff_t>((i + 1) * s.count_v))));
  return {{"degree_u", s.degree_u},
          {"degree_v", s.degree_v},
          {"knots_u", s.knots_u},
          {"knots_v", s.knots_v},
          {"control_points", rows}};
}

BSplineSurface read_surface(const std::string& path) {
  const nlohmann::json j = parse_json(path);
  BSplineSurface s;
  try {
    s.degree_u = j.at("degree_u").get<int>();
    s.degree_v = j.at("degree_v").get<int>();
    s.knots_u = j.at("knots_u").get<std::vector<double>>();
    s.knots_v = j.at("knots_v").get<std::vector<double>>();
    const auto& rows = j.at("control_points");
    s.count_u = rows.size();
    s.count_v = s.count_u ? rows.at(0).size() : 0;
    for (const auto& row : rows) {
      if (row.size() != s.count_v) throw InputError(path, "", "control_points rows differ in length");
      for (const auto& p : row) {
        const auto c = p.get<std::vector<double>>();
        if (c.size() != 3) throw InputError(path, "", "a control point is [x, y, z]");
        s.control.emplace_back(c[0], c[1], c[2]);
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "", std::string("not a B-spline surface (") + e.what() + ")");
  }
  if (const std::string problem = s.check(); !problem.empty()) throw InputError(path, "", problem);
  return s;
}

}  // namespace lsproj::io
