#include "io/ply.hpp"

#include <lsproj/errors.hpp>
#include "io/atomic_file.hpp"
#include "io/byte_reader.hpp"
#include "io/text.hpp"

#include <cmath>
#include <optional>
#include <sstream>

namespace lsproj::io {

namespace {

constexpr std::size_t kMaxHeaderBytes = 1 << 20;

// The magic line, allowing the trailing blanks and "\r" that some writers emit.
bool is_magic(std::string_view line) {
  while (!line.empty() && (line.back() == ' ' || line.back() == '\t' || line.back() == '\r'))
    line.remove_suffix(1);
  return line == "ply";
}

std::optional<ScalarType> ply_type(std::string_view s) {
  if (s == "char" || s == "int8") return ScalarType::i8;
  if (s == "uchar" || s == "uint8") return ScalarType::u8;
  if (s == "short" || s == "int16") return ScalarType::i16;
  if (s == "ushort" || s == "uint16") return ScalarType::u16;
  if (s == "int" || s == "int32") return ScalarType::i32;
  if (s == "uint" || s == "uint32") return ScalarType::u32;
  if (s == "float" || s == "float32") return ScalarType::f32;
  if (s == "double" || s == "float64") return ScalarType::f64;
  return std::nullopt;
}

// PLY has no 64-bit integers: such attributes are written as double (exact below 2^53).
ScalarType ply_storable(ScalarType t) {
  return (t == ScalarType::i64 || t == ScalarType::u64) ? ScalarType::f64 : t;
}

std::string ply_name(ScalarType t) {
  switch (t) {
    case ScalarType::i8:
      return "char";
    case ScalarType::u8:
      return "uchar";
    case ScalarType::i16:
      return "short";
    case ScalarType::u16:
      return "ushort";
    case ScalarType::i32:
      return "int";
    case ScalarType::u32:
      return "uint";
    case ScalarType::f32:
      return "float";
    default:
      return "double";
  }
}

int coordinate_axis(const std::string& name) {
  return name == "x" ? 0 : name == "y" ? 1 : name == "z" ? 2 : -1;
}

std::string line_pos(std::uint64_t line) {
  return "line " + std::to_string(line);
}

PlyLayout parse_header(ByteReader& in) {
  PlyLayout layout;
  std::string line;
  std::vector<std::string_view> tok;
  const std::string& file = in.path();
  if (!in.read_line(line, 64) || !is_magic(line))
    throw InputError(file, "line 1", "not a PLY file (missing 'ply' magic)");
  bool have_format = false;
  for (;;) {
    if (in.offset() > kMaxHeaderBytes)
      throw InputError(file, line_pos(in.line_number()), "PLY header longer than 1 MiB");
    if (!in.read_line(line, 1 << 16))
      throw InputError(file, line_pos(in.line_number()), "PLY header has no 'end_header'");
    const auto pos = line_pos(in.line_number());
    split_fields(line, ' ', tok);
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "end_header") break;
    if (key == "comment" || key == "obj_info") {
      layout.comments.push_back(line);
    } else if (key == "format") {
      if (tok.size() != 3) throw InputError(file, pos, "malformed 'format' line");
      if (tok[1] == "ascii")
        layout.encoding = PlyEncoding::ascii;
      else if (tok[1] == "binary_little_endian")
        layout.encoding = PlyEncoding::binary_le;
      else if (tok[1] == "binary_big_endian")
        layout.encoding = PlyEncoding::binary_be;
      else
        throw InputError(file, pos, "unknown PLY format '" + std::string(tok[1]) + "'");
      have_format = true;
    } else if (key == "element") {
      if (tok.size() != 3) throw InputError(file, pos, "malformed 'element' line");
      PlyElement e;
      e.name = tok[1];
      double count = 0;
      if (!parse_double(tok[2], count) || count < 0 || count != std::floor(count) || count > 1.8e19)
        throw InputError(file, pos,
                         "element count '" + std::string(tok[2]) + "' is not a non-negative integer");
      e.count = static_cast<std::uint64_t>(count);
      layout.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (layout.elements.empty()) throw InputError(file, pos, "'property' before any 'element'");
      if (layout.elements.back().properties.size() == kMaxAttributes)
        throw InputError(file, pos,
                         "element '" + layout.elements.back().name + "' has more than the limit of " +
                             std::to_string(kMaxAttributes) + " properties");
      PlyProperty p;
      if (tok.size() == 5 && tok[1] == "list") {
        const auto ct = ply_type(tok[2]), it = ply_type(tok[3]);
        if (!ct || !it || is_float(*ct)) throw InputError(file, pos, "bad list property types");
        p.is_list = true;
        p.count_type = *ct;
        p.count_type_name = tok[2];
        p.type = *it;
        p.type_name = tok[3];
        p.name = tok[4];
      } else if (tok.size() == 3) {
        const auto t = ply_type(tok[1]);
        if (!t) throw InputError(file, pos, "unknown property type '" + std::string(tok[1]) + "'");
        p.type = *t;
        p.type_name = tok[1];
        p.name = tok[2];
      } else {
        throw InputError(file, pos, "malformed 'property' line");
      }
      layout.elements.back().properties.push_back(std::move(p));
    } else {
      throw InputError(file, pos, "unknown PLY header keyword '" + std::string(key) + "'");
    }
  }
  if (!have_format) throw InputError(file, "header", "PLY header has no 'format' line");
  bool found = false;
  for (std::size_t i = 0; i < layout.elements.size(); ++i)
    if (layout.elements[i].name == "vertex") {
      layout.vertex = i;
      found = true;
    }
  if (!found) throw InputError(file, "header", "PLY file has no 'vertex' element");
  const auto& v = layout.elements[layout.vertex];
  int axes = 0;
  for (const auto& p : v.properties) {
    if (p.is_list)
      throw InputError(
          file, "header",
          "vertex property '" + p.name + "' is a list; list properties of vertices are not supported");
    if (coordinate_axis(p.name) >= 0) ++axes;
  }
  if (axes != 3)
    throw InputError(file, "header", "vertex element needs exactly one each of properties x, y and z");
  return layout;
}

std::size_t record_size(const PlyElement& e) {
  std::size_t n = 0;
  for (const auto& p : e.properties) n += size_of(p.type);
  return n;
}

bool has_lists(const PlyElement& e) {
  for (const auto& p : e.properties)
    if (p.is_list) return true;
  return false;
}

// Reads an element other than vertex into its raw body, checking it is complete.
void read_raw_element(ByteReader& in, PlyElement& e, PlyEncoding enc) {
  const std::string& file = in.path();
  if (enc == PlyEncoding::ascii) {
    std::string line;
    for (std::uint64_t k = 0; k < e.count;) {
      if (!in.read_line(line))
        throw InputError(file, line_pos(in.line_number()),
                         "unexpected end of file in element '" + e.name + "' (" + std::to_string(k) + " of " +
                             std::to_string(e.count) + " read)");
      if (line.find_first_not_of(" \t") == std::string::npos) continue;
      e.data.insert(e.data.end(), line.begin(), line.end());
      e.data.push_back('\n');
      ++k;
    }
    return;
  }
  const bool big = enc == PlyEncoding::binary_be;
  if (!has_lists(e)) {
    const std::size_t rec = record_size(e);
    if (rec && e.count > in.remaining() / rec)
      throw InputError(file, "byte " + std::to_string(in.offset()),
                       "element '" + e.name + "' claims " + std::to_string(e.count) +
                           " items but the file is too short for them");
    in.read_append(e.data, e.count * rec, ("element '" + e.name + "'").c_str());
    return;
  }
  std::uint8_t buf[8];
  for (std::uint64_t k = 0; k < e.count; ++k) {
    for (const auto& p : e.properties) {
      if (!p.is_list) {
        const std::size_t w = size_of(p.type);
        in.read_exact(buf, w, ("element '" + e.name + "'").c_str());
        e.data.insert(e.data.end(), buf, buf + w);
        continue;
      }
      const std::size_t cw = size_of(p.count_type);
      in.read_exact(buf, cw, ("list count in element '" + e.name + "'").c_str());
      if (big) swap_each(buf, cw, 1);
      const double count = load_as(p.count_type, buf);  // an integer type of at most 32 bits: exact
      if (big) swap_each(buf, cw, 1);
      e.data.insert(e.data.end(), buf, buf + cw);
      const std::uint64_t bytes =
          count < 0 ? 0 : static_cast<std::uint64_t>(count) * size_of(p.type);  // checked before the cast
      if (count < 0 || bytes > in.remaining())
        throw InputError(file, "byte " + std::to_string(in.offset()),
                         "list in element '" + e.name + "' item " + std::to_string(k) +
                             " has an impossible length " + std::to_string(static_cast<long long>(count)));
      in.read_append(e.data, bytes, ("list in element '" + e.name + "'").c_str());
    }
  }
}

class PlySource final : public ChunkSource {
 public:
  explicit PlySource(const std::string& path) : in_(path) {
    layout_ = parse_header(in_);
    auto& v = layout_.elements[layout_.vertex];
    for (const auto& p : v.properties) {
      const int axis = coordinate_axis(p.name);
      columns_.push_back(axis >= 0 ? -1 - axis : static_cast<int>(schema_.add_attribute(p.name, p.type)));
    }
    for (std::size_t i = 0; i < layout_.vertex; ++i)
      read_raw_element(in_, layout_.elements[i], layout_.encoding);
    if (layout_.encoding != PlyEncoding::ascii) {
      const std::size_t rec = record_size(v);
      if (v.count > in_.remaining() / rec)
        throw InputError(in_.path(), "header",
                         "vertex element claims " + std::to_string(v.count) + " vertices (" +
                             std::to_string(rec) + " bytes each) but only " +
                             std::to_string(in_.remaining()) + " bytes follow the header");
    }
  }

  Cloud schema() const override { return schema_.empty_like(); }
  Layout layout() const override { return layout_; }

  std::size_t read(Cloud& chunk, std::size_t max_points) override {
    const auto& v = layout_.elements[layout_.vertex];
    const std::size_t n =
        static_cast<std::size_t>(std::min<std::uint64_t>(chunk_rows(schema_, max_points), v.count - done_));
    if (chunk.attributes.size() != schema_.attributes.size()) chunk = schema_.empty_like();
    chunk.resize(n);
    if (layout_.encoding == PlyEncoding::ascii)
      read_ascii(chunk, n);
    else
      read_binary(chunk, n);
    done_ += n;
    if (n == 0 && !finished_) {
      for (std::size_t i = layout_.vertex + 1; i < layout_.elements.size(); ++i)
        read_raw_element(in_, layout_.elements[i], layout_.encoding);
      finished_ = true;
    }
    return n;
  }

 private:
  // A non-finite coordinate is bad input. `line` is the ascii line, 0 for binary files.
  void put(Cloud& chunk, std::size_t row, int column, ScalarType type, const std::uint8_t* value,
           std::uint64_t line) {
    if (column >= 0) {
      std::memcpy(chunk.attributes[column].raw(row), value, size_of(type));
      return;
    }
    const int axis = -1 - column;
    const double d = load_as(type, value);
    if (!std::isfinite(d))
      throw InputError(
          in_.path(), line ? line_pos(line) : "vertex " + std::to_string(done_ + row),
          std::string("coordinate ") + "xyz"[axis] + " is " + (std::isnan(d) ? "NaN" : "infinite"));
    (axis == 0 ? chunk.x : axis == 1 ? chunk.y : chunk.z)[row] = d;
  }

  void read_binary(Cloud& chunk, std::size_t n) {
    const auto& v = layout_.elements[layout_.vertex];
    const std::size_t rec = record_size(v);
    buffer_.resize(n * rec);
    in_.read_exact(buffer_.data(), buffer_.size(), "vertex data");
    const bool big = layout_.encoding == PlyEncoding::binary_be;
    const std::uint8_t* p = buffer_.data();
    for (std::size_t r = 0; r < n; ++r) {
      for (std::size_t k = 0; k < v.properties.size(); ++k) {
        const ScalarType t = v.properties[k].type;
        std::uint8_t value[8];
        std::memcpy(value, p, size_of(t));
        if (big) swap_each(value, size_of(t), 1);
        put(chunk, r, columns_[k], t, value, 0);
        p += size_of(t);
      }
    }
  }

  void read_ascii(Cloud& chunk, std::size_t n) {
    const auto& v = layout_.elements[layout_.vertex];
    for (std::size_t r = 0; r < n;) {
      if (!in_.read_line(line_))
        throw InputError(in_.path(), line_pos(in_.line_number()),
                         "unexpected end of file: " + std::to_string(done_ + r) + " of " +
                             std::to_string(v.count) + " vertices read");
      split_fields(line_, ' ', fields_);
      if (fields_.empty()) continue;
      const auto pos = line_pos(in_.line_number());
      if (fields_.size() != v.properties.size())
        throw InputError(in_.path(), pos,
                         "expected " + std::to_string(v.properties.size()) + " values for a vertex, found " +
                             std::to_string(fields_.size()));
      for (std::size_t k = 0; k < fields_.size(); ++k) {
        const auto& prop = v.properties[k];
        std::uint8_t value[8];
        if (!parse_scalar(fields_[k], prop.type, value))
          throw InputError(in_.path(), pos,
                           "'" + std::string(fields_[k]) + "' is not a valid " + prop.type_name +
                               " for property " + prop.name);
        put(chunk, r, columns_[k], prop.type, value, in_.line_number());
      }
      ++r;
    }
  }

  ByteReader in_;
  PlyLayout layout_;
  Cloud schema_;
  std::vector<int> columns_;  // per vertex property: attribute index, or -1 - axis for x, y, z
  std::uint64_t done_ = 0;
  bool finished_ = false;
  std::vector<std::uint8_t> buffer_;
  std::string line_;
  std::vector<std::string_view> fields_;
};

const char* encoding_name(PlyEncoding e) {
  return e == PlyEncoding::ascii       ? "ascii"
         : e == PlyEncoding::binary_le ? "binary_little_endian"
                                       : "binary_big_endian";
}

class PlySink final : public ChunkSink {
 public:
  PlySink(const std::string& path, PlyLayout layout, const Cloud& schema, std::uint64_t count)
      : out_(path), layout_(std::move(layout)), count_(count) {
    auto& v = layout_.elements[layout_.vertex];
    v.count = count;
    std::vector<bool> used(schema.attributes.size(), false);
    for (const auto& p : v.properties) {
      const int axis = coordinate_axis(p.name);
      if (axis >= 0) {
        columns_.push_back(-1 - axis);
        continue;
      }
      int found = -1;
      for (std::size_t k = 0; k < schema.attributes.size(); ++k)
        if (schema.attributes[k].name() == p.name) found = static_cast<int>(k);
      if (found < 0)
        throw OutputError(
            path, "the points have no attribute '" + p.name + "' for PLY vertex property '" + p.name + "'");
      used[found] = true;
      columns_.push_back(found);
    }
    for (std::size_t k = 0; k < schema.attributes.size(); ++k) {
      if (used[k]) continue;
      const auto t = ply_storable(schema.attributes[k].type());
      v.properties.push_back({schema.attributes[k].name(), t, ply_name(t), false, ScalarType::u8, ""});
      columns_.push_back(static_cast<int>(k));
    }
    write_header();
    for (std::size_t i = 0; i < layout_.vertex; ++i)
      out_.write(layout_.elements[i].data.data(), layout_.elements[i].data.size());
  }

  void write(const Cloud& chunk) override {
    const auto& v = layout_.elements[layout_.vertex];
    text_.clear();
    bytes_.clear();
    const bool big = layout_.encoding == PlyEncoding::binary_be;
    for (std::size_t r = 0; r < chunk.size(); ++r) {
      for (std::size_t k = 0; k < v.properties.size(); ++k) {
        const ScalarType t = v.properties[k].type;
        std::uint8_t value[8];
        const int c = columns_[k];
        if (c < 0) {
          const int axis = -1 - c;
          store_as(t, (axis == 0 ? chunk.x : axis == 1 ? chunk.y : chunk.z)[r], value);
        } else if (chunk.attributes[c].type() == t) {
          std::memcpy(value, chunk.attributes[c].raw(r), size_of(t));
        } else {
          store_as(t, chunk.attributes[c].get(r), value);
        }
        if (layout_.encoding == PlyEncoding::ascii) {
          if (k) text_.push_back(' ');
          append_raw(text_, t, value);
        } else {
          if (big) swap_each(value, size_of(t), 1);
          bytes_.insert(bytes_.end(), value, value + size_of(t));
        }
      }
      if (layout_.encoding == PlyEncoding::ascii) text_.push_back('\n');
    }
    out_.write(text_);
    out_.write(bytes_.data(), bytes_.size());
    written_ += chunk.size();
  }

  void commit() override {
    if (written_ != count_)
      throw OutputError(out_.path(), "internal: " + std::to_string(written_) + " vertices written, " +
                                         std::to_string(count_) + " declared");
    for (std::size_t i = layout_.vertex + 1; i < layout_.elements.size(); ++i)
      out_.write(layout_.elements[i].data.data(), layout_.elements[i].data.size());
    out_.commit();
  }

 private:
  void write_header() {
    std::ostringstream h;
    h << "ply\nformat " << encoding_name(layout_.encoding) << " 1.0\n";
    for (const auto& c : layout_.comments) h << c << '\n';
    for (const auto& e : layout_.elements) {
      h << "element " << e.name << ' ' << e.count << '\n';
      for (const auto& p : e.properties) {
        if (p.is_list)
          h << "property list " << p.count_type_name << ' ' << p.type_name << ' ' << p.name << '\n';
        else
          h << "property " << p.type_name << ' ' << p.name << '\n';
      }
    }
    h << "end_header\n";
    out_.write(h.str());
  }

  AtomicFile out_;
  PlyLayout layout_;
  std::uint64_t count_ = 0, written_ = 0;
  std::vector<int> columns_;
  std::string text_;
  std::vector<std::uint8_t> bytes_;
};

}  // namespace

std::unique_ptr<ChunkSource> open_ply_source(const std::string& path) {
  return std::make_unique<PlySource>(path);
}

std::unique_ptr<ChunkSink> open_ply_sink(const std::string& path, const PlyLayout& layout,
                                         const Cloud& schema, std::uint64_t count) {
  return std::make_unique<PlySink>(path, layout, schema, count);
}

PlyLayout ply_layout_for(const Cloud& schema, PlyEncoding encoding) {
  PlyLayout layout;
  layout.encoding = encoding;
  layout.comments.push_back("comment written by lsproj");
  PlyElement v;
  v.name = "vertex";
  for (const char* axis : {"x", "y", "z"})
    v.properties.push_back({axis, ScalarType::f64, "double", false, ScalarType::u8, ""});
  for (const auto& a : schema.attributes) {
    const auto t = ply_storable(a.type());
    v.properties.push_back({a.name(), t, ply_name(t), false, ScalarType::u8, ""});
  }
  layout.elements.push_back(std::move(v));
  return layout;
}

}  // namespace lsproj::io
