// What `lsproj info` prints of a point file: format, point count, bounds, attributes and spacing.
#pragma once

#include <cstddef>
#include <string>

namespace lsproj {

// Lines "key: value", each ending in a newline; throws InputError where the file cannot be read.
std::string describe_file(const std::string& path, std::size_t chunk_points);

}  // namespace lsproj
