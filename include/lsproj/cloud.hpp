// The structure-of-arrays cloud store: x, y, z columns in double plus typed attribute columns.
// Readers fill it chunk by chunk; kernels read its coordinate columns as spans (CloudView).
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lsproj {

using Vec3 = Eigen::Vector3d;

enum class ScalarType : std::uint8_t { i8, u8, i16, u16, i32, u32, i64, u64, f32, f64 };

// Bytes a value of type t takes (inline: every attribute access goes through it).
constexpr std::size_t size_of(ScalarType t) {
  switch (t) {
    case ScalarType::i8:
    case ScalarType::u8:
      return 1;
    case ScalarType::i16:
    case ScalarType::u16:
      return 2;
    case ScalarType::i32:
    case ScalarType::u32:
    case ScalarType::f32:
      return 4;
    default:
      return 8;
  }
}
std::string_view name_of(ScalarType t);  // "int8", "uint16", "float64", ...
bool is_float(ScalarType t);
// Native bytes of type t at p, converted to double / from double (integers rounded and clamped).
double load_as(ScalarType t, const std::uint8_t* p);
void store_as(ScalarType t, double v, std::uint8_t* p);

// One per-point attribute, stored as raw native values of its type so that every value passes
// through a read and a write unchanged.
class AttributeColumn {
 public:
  AttributeColumn(std::string name, ScalarType type) : name_(std::move(name)), type_(type) {}

  const std::string& name() const { return name_; }
  ScalarType type() const { return type_; }
  std::size_t size() const { return bytes_.size() / size_of(type_); }
  void resize(std::size_t n) { bytes_.resize(n * size_of(type_)); }
  void reserve(std::size_t n) { bytes_.reserve(n * size_of(type_)); }

  std::uint8_t* raw(std::size_t i) { return bytes_.data() + i * size_of(type_); }
  const std::uint8_t* raw(std::size_t i) const { return bytes_.data() + i * size_of(type_); }

  // The value converted to double (exact for every type but 64-bit integers above 2^53).
  double get(std::size_t i) const { return load_as(type_, raw(i)); }
  // Stores v converted to the column's type (integers are rounded and clamped to the type's range).
  void set(std::size_t i, double v) { store_as(type_, v, raw(i)); }

  template <class T>
  T value(std::size_t i) const {
    T v;
    std::memcpy(&v, raw(i), sizeof(T));
    return v;
  }

  void append_from(const AttributeColumn& other);

 private:
  std::string name_;
  ScalarType type_;
  std::vector<std::uint8_t> bytes_;
};

struct Bounds {
  Vec3 min = Vec3::Constant(0.0);
  Vec3 max = Vec3::Constant(0.0);
  bool empty = true;
  double diagonal() const { return empty ? 0.0 : (max - min).norm(); }
};

class Cloud;
// A cloud of the given points, no attributes (curves' samples, transformed copies).
Cloud cloud_of(std::span<const Vec3> points);

// One coordinate of a cloud's points, read-only: n values `stride` doubles apart. Stride 1 is a
// column of a Cloud (what kernels take, as a span); stride 3 is the x, y or z of interleaved points,
// such as a C-contiguous (N, 3) array holds, read where it lies.
class CoordinateColumn {
 public:
  CoordinateColumn() = default;
  CoordinateColumn(std::span<const double> values) : data_(values.data()), size_(values.size()) {}
  CoordinateColumn(std::span<double> values) : data_(values.data()), size_(values.size()) {}
  CoordinateColumn(const std::vector<double>& values) : data_(values.data()), size_(values.size()) {}
  CoordinateColumn(const double* first, std::size_t size, std::size_t stride)
      : data_(first), size_(size), stride_(stride) {}

  double operator[](std::size_t i) const { return data_[i * stride_]; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::size_t stride() const { return stride_; }
  const double* first_value() const { return data_; }  // value i lies at first_value()[i * stride()]
  CoordinateColumn subspan(std::size_t offset, std::size_t count) const {
    return {data_ + offset * stride_, count, stride_};
  }
  CoordinateColumn first(std::size_t count) const { return subspan(0, count); }
  // The values as a span: a contiguous column only (std::logic_error for a strided one, which only
  // the points a call reads in place are, never an index's).
  std::span<const double> contiguous() const;
  operator std::span<const double>() const { return contiguous(); }
  const double* data() const { return contiguous().data(); }
  const double* begin() const { return contiguous().data(); }
  const double* end() const { return contiguous().data() + size_; }

 private:
  const double* data_ = nullptr;
  std::size_t size_ = 0, stride_ = 1;
};

// Read-only views of the coordinates of a cloud (what kernels and projections take).
struct CloudView {
  CoordinateColumn x, y, z;
  std::size_t size() const { return x.size(); }
  Vec3 point(std::size_t i) const { return {x[i], y[i], z[i]}; }
  // Interleaved points x0 y0 z0 x1 ..., n of them, `stride` doubles from one point to the next (3:
  // a C-contiguous (n, 3) array), read in place.
  static CloudView interleaved(const double* xyz, std::size_t n, std::size_t stride = 3) {
    return {{xyz, n, stride}, {xyz + 1, n, stride}, {xyz + 2, n, stride}};
  }
};

class Cloud {
 public:
  std::vector<double> x, y, z;
  std::vector<AttributeColumn> attributes;

  std::size_t size() const { return x.size(); }
  bool empty() const { return x.empty(); }
  CloudView view() const { return {x, y, z}; }
  operator CloudView() const { return view(); }  // a Cloud is read wherever a view is
  Vec3 point(std::size_t i) const { return {x[i], y[i], z[i]}; }

  // Adds an attribute column (sized to the current point count) and returns its index. Like
  // std::vector, it invalidates references to the other columns.
  std::size_t add_attribute(std::string name, ScalarType type);
  const AttributeColumn* find(std::string_view name) const;
  AttributeColumn* find(std::string_view name);

  void resize(std::size_t n);
  void reserve(std::size_t n);
  void push_point(double px, double py, double pz);  // attributes are resized, values zero

  // Appends the points of a chunk with the same attribute schema.
  void append(const Cloud& chunk);
  // Same schema, no points.
  Cloud empty_like() const;

  Bounds bounds() const;
};

}  // namespace lsproj
