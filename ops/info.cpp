#include "ops/info.hpp"

#include "engine/spacing.hpp"
#include "io/e57.hpp"
#include "io/format.hpp"
#include "io/text.hpp"

#include <sstream>

namespace lsproj {

namespace {

// An E57 file's scans: name, points, fields, pose; its images, listed.
std::string e57_scans(const std::string& path) {
  const io::E57Summary e = io::describe_e57(path);
  std::ostringstream out;
  out << "e57: version " << e.version_major << "." << e.version_minor << ", guid " << e.guid << ", "
      << e.scans.size() << " scans, " << e.images << " images (not read)\n";
  for (std::size_t i = 0; i < e.scans.size(); ++i) {
    const io::E57Scan& s = e.scans[i];
    out << "scan " << i << ": '" << s.name << "', " << s.points << " points, "
        << (s.spherical ? "spherical" : "cartesian") << ", fields";
    for (const auto& f : s.fields) out << " " << f;
    out << ", pose rotation (w x y z) " << s.rotation[0] << " " << s.rotation[1] << " " << s.rotation[2]
        << " " << s.rotation[3] << " translation " << s.translation[0] << " " << s.translation[1] << " "
        << s.translation[2] << "\n";
  }
  return out.str();
}

}  // namespace

std::string describe_file(const std::string& path, std::size_t chunk_points) {
  const auto loaded = io::read_cloud(path, chunk_points);
  const Cloud& c = loaded.cloud;
  const auto b = c.bounds();
  std::ostringstream out;
  out << "file: " << path << "\n";
  const bool e57 = io::format_of(path) == io::Format::e57;
  out << "format: " << io::describe(loaded.layout) << "\n";
  if (e57) out << e57_scans(path);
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
