// E57 (ASTM E2807), the terrestrial scanners' format: the file header, 1024-byte pages each checked
// against its CRC-32C, the XML section (pugixml; no DTD, no entities but XML's five), and the
// data3D scans' compressed vectors (the bitpack codec: integers, scaled integers, single and
// double floats), cartesian or spherical coordinates, each scan's pose applied so that the scans
// merge into one cloud, read in chunks; and a writer of one scan.
#pragma once

#include "io/chunk.hpp"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lsproj::io {

// What `lsproj info` says of an E57 file.
struct E57Scan {
  std::string name;
  std::uint64_t points = 0;
  std::vector<std::string> fields;  // the prototype's, as the file names them
  bool spherical = false;
  double rotation[4] = {1, 0, 0, 0};  // w, x, y, z
  double translation[3] = {0, 0, 0};
};
struct E57Summary {
  std::uint32_t version_major = 1, version_minor = 0;
  std::string guid;
  std::vector<E57Scan> scans;
  std::size_t images = 0;  // images2D, listed and not read
};
E57Summary describe_e57(const std::string& path);

// Every scan's points, posed, one after the other. Columns: red, green, blue (uint16, rescaled
// from the colour limits to 0-65535), intensity (uint16, from the intensity limits), return_number
// and number_of_returns (uint8), row and column (int32), gps_time (the time stamp, float64), where
// some scan has them. Points whose cartesianInvalidState (or sphericalInvalidState) is 2 have no
// coordinates and are skipped.
// With `scan`, that scan alone (its pose applied); one past the last is a UsageError naming the count.
std::unique_ptr<ChunkSource> open_e57_source(const std::string& path, std::optional<std::size_t> scan = {});

// One scan with the identity pose: cartesian coordinates in the precision of the file `like` was
// read from (a LAS file's scale and offset, or an E57 file's, as 32-bit scaled integers; an E57 or
// PLY file's single floats), doubles otherwise; red, green, blue and intensity where the
// schema has them (uint16 columns as 16-bit integers with limits 0-65535, others rescaled from
// [0, 1] or clamped); the pages' CRCs; a GUID made from the points' bytes (the same points, the
// same file). `count` points are expected.
std::unique_ptr<ChunkSink> open_e57_sink(const std::string& path, const Cloud& schema, std::uint64_t count,
                                         const Layout& like = {});

}  // namespace lsproj::io
