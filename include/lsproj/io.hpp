// Point files in one call each: read a whole file (PLY, XYZ/TXT/PTS, CSV, LAS, LAZ, E57 by extension), write
// a cloud in the format its path names. A file read keeps how it was encoded (header, other
// elements, VLRs, field layout), which writing it back to the same format reuses.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/errors.hpp>

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

namespace lsproj {

struct FileLayout;  // how a file was encoded (io/chunk.hpp)

struct PointFile {
  Cloud cloud;
  std::shared_ptr<const FileLayout> layout;  // null for a cloud not read from a file
};

// Reads a whole file; throws InputError naming the file, the position and the problem. `scan`: an
// E57 file's one scan (numbered from 0; UsageError past the last, or for another format); unset:
// every scan, posed and merged.
PointFile read(const std::string& path, std::optional<std::size_t> scan = {});
// Writes atomically (no partial file on failure); throws OutputError where it cannot.
void write(const std::string& path, const Cloud& cloud);
// The same, keeping `file`'s encoding where `path` names its format.
void write(const std::string& path, const PointFile& file);

// Removes the temporary file of every output still being written (each is renamed into place only
// once complete). Async-signal-safe: a program's SIGINT/SIGTERM handler calls it so that an
// interrupted run leaves nothing behind.
void remove_partial_outputs() noexcept;

}  // namespace lsproj
