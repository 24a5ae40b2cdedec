// PLY reader and writer (ascii, binary little- and big-endian). Vertex x, y, z become the cloud's
// coordinates; every other vertex property and every other element passes through unchanged.
#pragma once

#include "io/chunk.hpp"

#include <memory>
#include <string>

namespace lsproj::io {

std::unique_ptr<ChunkSource> open_ply_source(const std::string& path);

// A writer of `count` points shaped like `layout` (vertex properties in its order; attributes of
// `schema` that it lacks are appended as new vertex properties).
std::unique_ptr<ChunkSink> open_ply_sink(const std::string& path, const PlyLayout& layout,
                                         const Cloud& schema, std::uint64_t count);

// A fresh layout for a cloud: one vertex element, x y z as double, then each attribute.
PlyLayout ply_layout_for(const Cloud& schema, PlyEncoding encoding = PlyEncoding::binary_le);

}  // namespace lsproj::io
