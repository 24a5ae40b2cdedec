#include "ops/info.hpp"

#include "engine/spacing.hpp"
#include "io/format.hpp"
#include "io/text.hpp"

#include <sstream>

namespace lsproj {

std::string describe_file(const std::string& path, std::size_t chunk_points) {
  const auto loaded = io::read_cloud(path, chunk_points);
  const Cloud& c = loaded.cloud;
  const auto b = c.bounds();
  std::ostringstream out;
  out << "file: " << path << "\n";
  out << "format: " << io::describe(loaded.layout) << "\n";
  out << "points: " << c.size() << "\n";
  if (!b.empty) {
    std::string line = "bounds: min";
    for (int k = 0; k < 3; ++k) io::append_double(line += ' ', b.min[k]);
    line += "  max";
    for (int k = 0; k < 3; ++k) io::append_double(line += ' ', b.max[k]);
    out << line << "\n";
    out << "diagonal: " << b.diagonal() << "\n";
  }
  out << "attributes:";
  if (c.attributes.empty()) out << " (none)";
  for (const auto& at : c.attributes) out << " " << at.name() << ":" << name_of(at.type());
  out << "\n";
  out << "spacing: " << estimate_spacing(c.view())
      << " (median distance to the nearest distinct neighbour, sampled)\n";
  return out.str();
}

}  // namespace lsproj
