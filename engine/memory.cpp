#include "engine/memory.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>

namespace lsproj {

namespace {
// Measured: 109 bytes a point and 6 MB at 0.5M and 2M points (a PLY of x y z doubles, 2 threads);
// rounded up so that the estimate stays above the peak.
constexpr double kBytesPerPoint = 128.0;
constexpr double kFixedBytes = 64.0 * (1 << 20);
// A separate query: its x, y, z, its Projection and its output row twice (the result columns and the
// sink's copy): measured 254 bytes a query projecting 2M queries onto 2M points; with a margin.
constexpr double kBytesPerQuery = 320.0;
}  // namespace

std::size_t estimated_job_bytes(std::size_t points, std::size_t attribute_bytes, std::size_t queries) {
  const double n = static_cast<double>(points);
  return static_cast<std::size_t>(kFixedBytes +
                                  n * (kBytesPerPoint + 2.0 * static_cast<double>(attribute_bytes)) +
                                  static_cast<double>(queries) * kBytesPerQuery);
}

std::size_t physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? static_cast<std::size_t>(pages) * static_cast<std::size_t>(page) : 0;
}

namespace {
rusage self_usage() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u;
}
}  // namespace

std::size_t peak_resident_bytes() {
  return static_cast<std::size_t>(self_usage().ru_maxrss) * 1024;  // Linux reports kilobytes
}

std::size_t major_page_faults() {
  return static_cast<std::size_t>(self_usage().ru_majflt);
}

std::size_t parse_size(const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || !(v > 0) || !std::isfinite(v)) return 0;
  double scale = 1.0;
  switch (*end) {
    case 'T':
    case 't':
      scale *= 1024;
      [[fallthrough]];
    case 'G':
    case 'g':
      scale *= 1024;
      [[fallthrough]];
    case 'M':
    case 'm':
      scale *= 1024;
      [[fallthrough]];
    case 'K':
    case 'k':
      scale *= 1024;
      ++end;
      break;
    default:
      break;
  }
  if (*end == 'B' || *end == 'b') ++end;
  const double bytes = v * scale;
  return *end == '\0' && bytes >= 1.0 && bytes < 1e19 ? static_cast<std::size_t>(bytes) : 0;
}

}  // namespace lsproj
