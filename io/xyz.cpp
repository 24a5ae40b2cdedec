#include "io/xyz.hpp"

#include <lsproj/errors.hpp>
#include "io/atomic_file.hpp"
#include "io/byte_reader.hpp"
#include "io/text.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <unordered_set>

namespace lsproj::io {

namespace {

bool skippable(const std::string& line) {
  const auto first = line.find_first_not_of(" \t");
  return first == std::string::npos || line[first] == '#' || line.compare(first, 2, "//") == 0;
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (auto& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

std::string unquote(std::string_view s) {
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front())
    s = s.substr(1, s.size() - 2);
  return std::string(s);
}

class XyzSource final : public ChunkSource {
  static constexpr std::size_t kFirstRows = 256;

 public:
  XyzSource(const std::string& path, char delimiter) : in_(path) {
    layout_.delimiter = delimiter;
    std::string line;
    next_data_line(line);
    if (is_count_line(line)) {  // PTS: the first line holds the point count
      layout_.count_line = true;
      claimed_ = std::stoull(line.substr(line.find_first_not_of(" \t")));
      next_data_line(line);
    }
    if (skippable(line)) {  // no data at all: an empty cloud with the three coordinates
      layout_.columns = {"x", "y", "z"};
      at_end_ = true;
      check_count();
      return;
    }
    if (delimiter == ' ' && line.find(',') != std::string::npos) layout_.delimiter = ',';
    split_fields(line, layout_.delimiter, fields_);
    bool numeric = true;
    for (auto f : fields_) {
      double d;
      numeric = numeric && parse_double(f, d);
    }
    if (fields_.size() < 3)
      throw InputError(path, line_pos(),
                       "expected at least 3 columns (x y z), found " + std::to_string(fields_.size()));
    if (fields_.size() > kMaxAttributes)
      throw InputError(path, line_pos(),
                       std::to_string(fields_.size()) + " columns, more than the limit of " +
                           std::to_string(kMaxAttributes));
    if (numeric) {
      for (std::size_t k = 0; k < fields_.size(); ++k)
        layout_.columns.push_back(k < 3 ? std::string(1, "xyz"[k]) : "col" + std::to_string(k));
      if (layout_.count_line) name_pts_columns();
      pending_ = line;
    } else {
      layout_.header = line;
      for (auto f : fields_) layout_.columns.push_back(unquote(f));
      find_coordinate_columns();
    }
    std::unordered_set<std::string> taken;
    for (std::size_t k = 0; k < layout_.columns.size(); ++k) {
      if (k == layout_.ix || k == layout_.iy || k == layout_.iz) {
        columns_.push_back(k == layout_.ix ? -1 : k == layout_.iy ? -2 : -3);
        continue;
      }
      std::string name = layout_.columns[k];
      if (name.empty() || taken.count(name) || lower(name) == "x" || lower(name) == "y" || lower(name) == "z")
        name = "col" + std::to_string(k);
      taken.insert(name);
      columns_.push_back(static_cast<int>(schema_.add_attribute(name, ScalarType::f64)));
    }
  }

  Cloud schema() const override { return schema_.empty_like(); }
  Layout layout() const override { return layout_; }

  std::size_t read(Cloud& chunk, std::size_t max_points) override {
    if (chunk.attributes.size() != schema_.attributes.size()) chunk = schema_.empty_like();
    max_points = chunk_rows(schema_, max_points);
    // Rows grow as lines arrive: a small file costs its own rows, not a whole chunk's.
    chunk.resize(std::min<std::size_t>(max_points, kFirstRows));
    std::size_t r = 0;
    std::string line;
    while (r < max_points && !at_end_) {
      if (pending_) {
        line = std::move(*pending_);
        pending_.reset();
      } else if (!in_.read_line(line)) {
        at_end_ = true;
        check_count();
        break;
      }
      if (skippable(line)) continue;
      if (r == chunk.size()) chunk.resize(std::min(max_points, 2 * r));
      parse_row(line, chunk, r++);
      ++rows_;
    }
    chunk.resize(r);
    return r;
  }

 private:
  std::string line_pos() const { return "line " + std::to_string(in_.line_number()); }

  void next_data_line(std::string& line) {
    line.clear();
    while (in_.read_line(line))
      if (!skippable(line)) return;
  }

  // A line of one non-negative integer: the point count of a PTS file (Leica's text export).
  static bool is_count_line(const std::string& line) {
    const auto first = line.find_first_not_of(" \t"), last = line.find_last_not_of(" \t");
    if (first == std::string::npos || last - first + 1 > 19) return false;
    for (std::size_t i = first; i <= last; ++i)
      if (!std::isdigit(static_cast<unsigned char>(line[i]))) return false;
    return true;
  }

  // PTS columns after x y z: intensity, then colour (x y z i, x y z r g b, x y z i r g b).
  void name_pts_columns() {
    auto& c = layout_.columns;
    if (c.size() == 4 || c.size() == 7) c[3] = "intensity";
    if (c.size() == 6 || c.size() == 7) {
      c[c.size() - 3] = "red";
      c[c.size() - 2] = "green";
      c[c.size() - 1] = "blue";
    }
  }

  void check_count() const {
    if (layout_.count_line && rows_ != claimed_)
      throw InputError(in_.path(), line_pos(),
                       "the first line gives " + std::to_string(claimed_) + " points but " +
                           std::to_string(rows_) + " follow");
  }

  void find_coordinate_columns() {
    std::size_t found[3] = {SIZE_MAX, SIZE_MAX, SIZE_MAX};
    for (std::size_t k = 0; k < layout_.columns.size(); ++k) {
      const auto n = lower(layout_.columns[k]);
      for (int a = 0; a < 3; ++a)
        if (n == std::string(1, "xyz"[a]) && found[a] == SIZE_MAX) found[a] = k;
    }
    if (found[0] != SIZE_MAX && found[1] != SIZE_MAX && found[2] != SIZE_MAX) {
      layout_.ix = found[0];
      layout_.iy = found[1];
      layout_.iz = found[2];
    }
  }

  void parse_row(const std::string& line, Cloud& chunk, std::size_t r) {
    split_fields(line, layout_.delimiter, fields_);
    if (fields_.size() != layout_.columns.size())
      throw InputError(in_.path(), line_pos(),
                       "expected " + std::to_string(layout_.columns.size()) + " fields, found " +
                           std::to_string(fields_.size()));
    for (std::size_t k = 0; k < fields_.size(); ++k) {
      double d;
      if (!parse_double(fields_[k], d))
        throw InputError(
            in_.path(), line_pos(),
            "field " + std::to_string(k + 1) + " ('" + std::string(fields_[k]) + "') is not a number");
      const int c = columns_[k];
      if (c >= 0) {
        chunk.attributes[c].set(r, d);
        continue;
      }
      if (!std::isfinite(d))
        throw InputError(
            in_.path(), line_pos(),
            std::string("coordinate ") + "xyz"[-1 - c] + " is " + (std::isnan(d) ? "NaN" : "infinite"));
      (c == -1 ? chunk.x : c == -2 ? chunk.y : chunk.z)[r] = d;
    }
  }

  ByteReader in_;
  XyzLayout layout_;
  Cloud schema_;
  std::vector<int> columns_;  // per column: attribute index, or -1, -2, -3 for x, y, z
  std::optional<std::string> pending_;
  bool at_end_ = false;
  std::uint64_t claimed_ = 0, rows_ = 0;  // a PTS count line's count, and the rows read
  std::vector<std::string_view> fields_;
};

class XyzSink final : public ChunkSink {
 public:
  XyzSink(const std::string& path, XyzLayout layout, const Cloud& schema, std::uint64_t count)
      : out_(path), layout_(std::move(layout)), count_(count) {
    std::vector<bool> used(schema.attributes.size(), false);
    for (std::size_t k = 0; k < layout_.columns.size(); ++k) {
      if (k == layout_.ix || k == layout_.iy || k == layout_.iz) {
        columns_.push_back(k == layout_.ix ? -1 : k == layout_.iy ? -2 : -3);
        continue;
      }
      // Columns are matched by position among the non-coordinate columns, as the reader named them.
      const std::size_t a = static_cast<std::size_t>(
          std::count_if(columns_.begin(), columns_.end(), [](int c) { return c >= 0; }));
      if (a >= schema.attributes.size())
        throw OutputError(path, "the points have fewer attributes than the XYZ layout's columns");
      used[a] = true;
      columns_.push_back(static_cast<int>(a));
    }
    std::string extra_names;
    for (std::size_t k = 0; k < schema.attributes.size(); ++k) {
      if (used[k]) continue;
      columns_.push_back(static_cast<int>(k));
      extra_names += layout_.delimiter;
      extra_names += schema.attributes[k].name();
    }
    if (layout_.count_line) out_.write(std::to_string(count) + "\n");
    if (layout_.header) out_.write(*layout_.header + extra_names + "\n");
  }

  void write(const Cloud& chunk) override {
    text_.clear();
    for (std::size_t r = 0; r < chunk.size(); ++r) {
      for (std::size_t k = 0; k < columns_.size(); ++k) {
        if (k) text_.push_back(layout_.delimiter);
        const int c = columns_[k];
        if (c >= 0)
          append_value(text_, chunk.attributes[c], r);
        else
          append_double(text_, (c == -1 ? chunk.x : c == -2 ? chunk.y : chunk.z)[r]);
      }
      text_.push_back('\n');
    }
    out_.write(text_);
    written_ += chunk.size();
  }

  void commit() override {
    if (layout_.count_line && written_ != count_)
      throw OutputError(out_.path(), "internal: " + std::to_string(written_) + " points written, " +
                                         std::to_string(count_) + " declared");
    out_.commit();
  }

 private:
  AtomicFile out_;
  XyzLayout layout_;
  std::uint64_t count_ = 0, written_ = 0;
  std::vector<int> columns_;
  std::string text_;
};

}  // namespace

std::unique_ptr<ChunkSource> open_xyz_source(const std::string& path, char delimiter) {
  return std::make_unique<XyzSource>(path, delimiter);
}

std::unique_ptr<ChunkSink> open_xyz_sink(const std::string& path, const XyzLayout& layout,
                                         const Cloud& schema, std::uint64_t count) {
  return std::make_unique<XyzSink>(path, layout, schema, count);
}

XyzLayout xyz_layout_for(const Cloud& schema, char delimiter) {
  XyzLayout layout;
  layout.delimiter = delimiter;
  layout.columns = {"x", "y", "z"};
  for (const auto& a : schema.attributes) layout.columns.push_back(a.name());
  if (!schema.attributes.empty() || delimiter == ',') {
    std::string h;
    for (std::size_t k = 0; k < layout.columns.size(); ++k)
      h += (k ? std::string(1, delimiter) : "") + layout.columns[k];
    layout.header = h;
  }
  return layout;
}

}  // namespace lsproj::io
