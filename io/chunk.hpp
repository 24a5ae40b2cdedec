// The stage interfaces of the I/O layer, after PDAL's streaming mode: a ChunkSource hands out
// points in fixed-size chunks, a ChunkSink takes them; a Layout remembers how a file was encoded.
#pragma once

#include <lsproj/cloud.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace lsproj::io {

// ---- What a reader learns about a file beyond its points, so a writer can reproduce it. ----

enum class PlyEncoding { ascii, binary_le, binary_be };

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::f32;  // the item type for lists
  std::string type_name;              // as spelled in the header ("float", "float32", ...)
  bool is_list = false;
  ScalarType count_type = ScalarType::u8;  // lists only
  std::string count_type_name;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::vector<std::uint8_t> data;  // elements other than vertex: raw body (bytes, or ascii lines)
};

struct PlyLayout {
  PlyEncoding encoding = PlyEncoding::binary_le;
  std::vector<std::string> comments;  // "comment ..." and "obj_info ..." header lines, verbatim
  std::vector<PlyElement> elements;
  std::size_t vertex = 0;  // index of the vertex element
};

struct XyzLayout {
  char delimiter = ' ';                // ' ' (any whitespace on input) or ','
  std::optional<std::string> header;   // the header line, verbatim
  bool count_line = false;             // PTS: a first line holding the point count
  std::vector<std::string> columns;    // one name per column
  std::size_t ix = 0, iy = 1, iz = 2;  // coordinate columns
};

struct LasLayout {
  std::uint8_t version_minor = 4;
  std::uint8_t point_format = 6;
  std::uint16_t record_length = 30;
  double scale[3] = {0.001, 0.001, 0.001};
  double offset[3] = {0.0, 0.0, 0.0};
  std::vector<std::uint8_t> head;  // header and VLRs: bytes [0, offset to point data)
  std::vector<std::uint8_t> tail;  // everything after the point records (waveforms, EVLRs)
};

// How an E57 file's coordinates were stored (the same in every scan read, with identity poses;
// doubles otherwise), for a writer to keep their precision.
struct E57Layout {
  enum class Coordinates { float64, float32, scaled } coordinates = Coordinates::float64;
  double scale[3] = {1, 1, 1}, offset[3] = {0, 0, 0};  // scaled: coordinate = raw x scale + offset
};

using Layout = std::variant<std::monostate, PlyLayout, XyzLayout, LasLayout, E57Layout>;

// ---- Stages. ----

// A source fills at most this many bytes of columns per chunk, whatever the caller's max_points:
// a header's column count or point count then never sizes an allocation beyond it.
inline constexpr std::size_t kMaxChunkBytes = std::size_t{16} << 20;

// The most attribute columns a source makes of one file (text columns, PLY properties of an
// element, LAS extra bytes): past it a file is refused, so a header cannot make a schema of
// millions of columns that every chunk would then carry.
inline constexpr std::size_t kMaxAttributes = 4096;

// The rows of a chunk of `schema`'s columns that fit kMaxChunkBytes (at least 1, at most max_points).
inline std::size_t chunk_rows(const Cloud& schema, std::size_t max_points) {
  std::size_t bytes = 3 * sizeof(double);
  for (const auto& a : schema.attributes) bytes += size_of(a.type());
  return std::min(max_points, std::max<std::size_t>(1, kMaxChunkBytes / bytes));
}

class ChunkSource {
 public:
  virtual ~ChunkSource() = default;
  // An empty cloud with this source's attribute columns.
  virtual Cloud schema() const = 0;
  // Replaces chunk's points with up to max_points next points (fewer where kMaxChunkBytes
  // caps them); returns how many (0 at the end, and only there).
  virtual std::size_t read(Cloud& chunk, std::size_t max_points) = 0;
  // The file's layout; complete once read() has returned 0.
  virtual Layout layout() const = 0;
};

class ChunkSink {
 public:
  virtual ~ChunkSink() = default;
  virtual void write(const Cloud& chunk) = 0;
  // Finishes the file and renames it into place; without it nothing is left behind.
  virtual void commit() = 0;
  // The schema's attributes this file cannot hold, which it does not write (a LAS point format's
  // fixed fields leave the others out).
  virtual std::vector<std::string> dropped() const { return {}; }
};

}  // namespace lsproj::io
