// LAS 1.0-1.4 reader and writer, uncompressed point formats 0-10 (0 and 1 in 1.0 and 1.1). Coordinates are
// scaled and offset integers; every per-point field, the VLRs and the EVLRs pass through unchanged.
#pragma once

#include "io/chunk.hpp"

#include <memory>
#include <string>

namespace lsproj::io {

std::unique_ptr<ChunkSource> open_las_source(const std::string& path);

// A writer of `count` points shaped like `layout`; the header's counts, per-return counts and
// bounds are recomputed from the points written. `compress`: LAZ (LASzip's chunked items, point
// formats 0-3; the LASzip VLR added after the layout's).
std::unique_ptr<ChunkSink> open_las_sink(const std::string& path, const LasLayout& layout,
                                         const Cloud& schema, std::uint64_t count, bool compress = false);

// The point count a LAS layout's header gives (LAS 1.4's 64-bit count where it holds one).
std::uint64_t las_point_count(const LasLayout& layout);

// A fresh LAS 1.4 layout for a cloud: point format 6, 7 or 8 by the attributes present (matched
// by the reader's field names), scale 1e-7 of the extent's order of magnitude, offset at the centre.
// legacy_formats (a fresh LAZ, which every LAZ reader then decodes): LAS 1.2, format 0-3 by GPS
// time and colour.
LasLayout las_layout_for(const Cloud& schema, const Bounds& bounds, bool legacy_formats = false);

// A fresh layout of a given version (1.2-1.4), point format (0-10; 6-10 need 1.4), extra bytes
// per record, scale and offset. Throws std::invalid_argument for impossible combinations.
LasLayout las_layout(std::uint8_t version_minor, std::uint8_t point_format, std::uint16_t extra_bytes,
                     const double scale[3], const double offset[3]);

// The attribute columns the reader produces for a point format (name and type), in record order.
std::vector<std::pair<std::string, ScalarType>> las_fields(std::uint8_t point_format);

}  // namespace lsproj::io
