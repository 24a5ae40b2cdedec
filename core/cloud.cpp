#include <lsproj/cloud.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lsproj {

std::span<const double> CoordinateColumn::contiguous() const {
  if (stride_ != 1 && size_ > 1)
    throw std::logic_error("a strided coordinate column was read as a contiguous span");
  return {data_, size_};
}

std::string_view name_of(ScalarType t) {
  switch (t) {
    case ScalarType::i8:
      return "int8";
    case ScalarType::u8:
      return "uint8";
    case ScalarType::i16:
      return "int16";
    case ScalarType::u16:
      return "uint16";
    case ScalarType::i32:
      return "int32";
    case ScalarType::u32:
      return "uint32";
    case ScalarType::i64:
      return "int64";
    case ScalarType::u64:
      return "uint64";
    case ScalarType::f32:
      return "float32";
    case ScalarType::f64:
      return "float64";
  }
  return "?";
}

bool is_float(ScalarType t) {
  return t == ScalarType::f32 || t == ScalarType::f64;
}

namespace {
template <class T>
T to_integer(double v) {
  if (std::isnan(v)) return T{0};
  const double r = std::nearbyint(v);
  if (r <= static_cast<double>(std::numeric_limits<T>::lowest())) return std::numeric_limits<T>::lowest();
  if (r >= static_cast<double>(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
  return static_cast<T>(r);
}
}  // namespace

double load_as(ScalarType t, const std::uint8_t* p) {
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (t) {
    case ScalarType::i8:
      return get(std::int8_t{});
    case ScalarType::u8:
      return get(std::uint8_t{});
    case ScalarType::i16:
      return get(std::int16_t{});
    case ScalarType::u16:
      return get(std::uint16_t{});
    case ScalarType::i32:
      return get(std::int32_t{});
    case ScalarType::u32:
      return get(std::uint32_t{});
    case ScalarType::i64:
      return get(std::int64_t{});
    case ScalarType::u64:
      return get(std::uint64_t{});
    case ScalarType::f32:
      return get(float{});
    case ScalarType::f64:
      return get(double{});
  }
  return 0.0;
}

void store_as(ScalarType t, double v, std::uint8_t* p) {
  auto put = [p](auto x) { std::memcpy(p, &x, sizeof x); };
  switch (t) {
    case ScalarType::i8:
      put(to_integer<std::int8_t>(v));
      break;
    case ScalarType::u8:
      put(to_integer<std::uint8_t>(v));
      break;
    case ScalarType::i16:
      put(to_integer<std::int16_t>(v));
      break;
    case ScalarType::u16:
      put(to_integer<std::uint16_t>(v));
      break;
    case ScalarType::i32:
      put(to_integer<std::int32_t>(v));
      break;
    case ScalarType::u32:
      put(to_integer<std::uint32_t>(v));
      break;
    case ScalarType::i64:
      put(to_integer<std::int64_t>(v));
      break;
    case ScalarType::u64:
      put(to_integer<std::uint64_t>(v));
      break;
    case ScalarType::f32:
      put(static_cast<float>(v));
      break;
    case ScalarType::f64:
      put(v);
      break;
  }
}

void AttributeColumn::append_from(const AttributeColumn& other) {
  if (other.type_ != type_) throw std::logic_error("attribute '" + name_ + "': type mismatch on append");
  bytes_.insert(bytes_.end(), other.bytes_.begin(), other.bytes_.end());
}

std::size_t Cloud::add_attribute(std::string name, ScalarType type) {
  attributes.emplace_back(std::move(name), type);
  attributes.back().resize(size());
  return attributes.size() - 1;
}

const AttributeColumn* Cloud::find(std::string_view name) const {
  for (const auto& a : attributes)
    if (a.name() == name) return &a;
  return nullptr;
}

AttributeColumn* Cloud::find(std::string_view name) {
  for (auto& a : attributes)
    if (a.name() == name) return &a;
  return nullptr;
}

void Cloud::resize(std::size_t n) {
  x.resize(n);
  y.resize(n);
  z.resize(n);
  for (auto& a : attributes) a.resize(n);
}

void Cloud::reserve(std::size_t n) {
  x.reserve(n);
  y.reserve(n);
  z.reserve(n);
  for (auto& a : attributes) a.reserve(n);
}

void Cloud::push_point(double px, double py, double pz) {
  x.push_back(px);
  y.push_back(py);
  z.push_back(pz);
  for (auto& a : attributes) a.resize(x.size());
}

void Cloud::append(const Cloud& chunk) {
  if (chunk.attributes.size() != attributes.size())
    throw std::logic_error("Cloud::append: chunk has another attribute schema");
  x.insert(x.end(), chunk.x.begin(), chunk.x.end());
  y.insert(y.end(), chunk.y.begin(), chunk.y.end());
  z.insert(z.end(), chunk.z.begin(), chunk.z.end());
  for (std::size_t k = 0; k < attributes.size(); ++k) attributes[k].append_from(chunk.attributes[k]);
}

Cloud Cloud::empty_like() const {
  Cloud c;
  for (const auto& a : attributes) c.attributes.emplace_back(a.name(), a.type());
  return c;
}

Bounds Cloud::bounds() const {
  Bounds b;
  if (empty()) return b;
  b.empty = false;
  b.min = b.max = point(0);
  for (std::size_t i = 1; i < size(); ++i) {
    const Vec3 p = point(i);
    b.min = b.min.cwiseMin(p);
    b.max = b.max.cwiseMax(p);
  }
  return b;
}

Cloud cloud_of(std::span<const Vec3> points) {
  Cloud c;
  c.reserve(points.size());
  for (const auto& p : points) c.push_point(p.x(), p.y(), p.z());
  return c;
}

}  // namespace lsproj
