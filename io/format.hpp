// Formats by file extension, and whole-file helpers over the chunk stages: read a cloud with its
// layout, write a cloud in the format its path names (reusing a layout of the same format).
#pragma once

#include "io/chunk.hpp"

#include <memory>
#include <optional>
#include <string>

namespace lsproj::io {

enum class Format { ply, xyz, csv, las, laz, e57 };

// .ply, .xyz/.txt/.pts, .csv, .las, .laz, .e57 (case-insensitive); throws InputError otherwise.
Format format_of(const std::string& path);

// What a reader is asked besides the path.
struct ReadOptions {
  std::optional<std::size_t> scan;  // E57: the one scan read (0-based); unset: every scan, posed and merged
};

// The reader for `path`'s format; a scan asked of a format without scans is a UsageError.
std::unique_ptr<ChunkSource> open_source(const std::string& path, const ReadOptions& options = {});

// One line naming a layout: "PLY binary_little_endian", "LAS 1.4 point format 6 (30-byte records)", ...
std::string describe(const Layout& layout);

// A sink for `count` points at `path`. Where `like` was read from a file of the same format, the
// output keeps its encoding, header, other elements and field layout; otherwise a fresh layout.
std::unique_ptr<ChunkSink> open_sink(const std::string& path, const Cloud& schema, std::uint64_t count,
                                     const Layout& like, const Bounds& bounds);

struct LoadedCloud {
  Cloud cloud;
  Layout layout;
};

// Reads a whole file in chunks of chunk_size points.
LoadedCloud read_cloud(const std::string& path, std::size_t chunk_size = 1 << 16,
                       const ReadOptions& options = {});

// Passes a whole cloud to a sink in chunks of chunk_size points, then commits it.
void write_chunks(ChunkSink& sink, const Cloud& cloud, std::size_t chunk_size = 1 << 16);

// Writes a whole cloud in chunks (atomically).
void write_cloud(const std::string& path, const Cloud& cloud, const Layout& like,
                 std::size_t chunk_size = 1 << 16);

}  // namespace lsproj::io
