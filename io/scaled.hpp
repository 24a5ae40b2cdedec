// Coordinates stored as 32-bit integers of a scale and an offset, as LAS records and E57's scaled
// integers hold them: coordinate = integer x scale + offset.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

namespace lsproj::io {

// The integer nearest (v - offset) / scale (ties to even), or nothing where an int32 cannot hold it
// (NaN included).
inline std::optional<std::int32_t> scaled_int32(double v, double scale, double offset) {
  const double q = std::nearbyint((v - offset) / scale);
  if (!(q >= std::numeric_limits<std::int32_t>::min() && q <= std::numeric_limits<std::int32_t>::max()))
    return std::nullopt;
  return static_cast<std::int32_t>(q);
}

}  // namespace lsproj::io
