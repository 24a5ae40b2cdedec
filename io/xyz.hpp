// XYZ / TXT / PTS / CSV reader and writer: whitespace- or comma-separated numbers, an optional
// header line naming the columns (or PTS's first line holding the point count, checked), and any
// extra columns carried through as float64 attributes.
#pragma once

#include "io/chunk.hpp"

#include <memory>
#include <string>

namespace lsproj::io {

// delimiter: ',' for comma-separated; ' ' to detect from the first data line.
std::unique_ptr<ChunkSource> open_xyz_source(const std::string& path, char delimiter = ' ');

// A writer of `count` points (written on a PTS count line where the layout has one).
std::unique_ptr<ChunkSink> open_xyz_sink(const std::string& path, const XyzLayout& layout,
                                         const Cloud& schema, std::uint64_t count);

// A fresh layout: x y z then each attribute; a header line when there are attributes or for CSV.
XyzLayout xyz_layout_for(const Cloud& schema, char delimiter);

}  // namespace lsproj::io
