#include "io/mesh.hpp"

#include <cstring>

namespace lsproj::io {

namespace {
template <class T>
void append(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // little-endian hosts only, as the PLY writer
  out.append(bytes, sizeof(T));
}
}  // namespace

std::string mesh_ply(const std::vector<Vec3>& vertices,
                     const std::vector<std::array<std::uint32_t, 3>>& triangles) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment lsproj surface\nelement vertex " +
                    std::to_string(vertices.size()) +
                    "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
                    std::to_string(triangles.size()) +
                    "\nproperty list uchar uint vertex_indices\nend_header\n";
  out.reserve(out.size() + vertices.size() * 24 + triangles.size() * 13);
  for (const Vec3& v : vertices) {
    append(out, v.x());
    append(out, v.y());
    append(out, v.z());
  }
  for (const auto& t : triangles) {
    append(out, std::uint8_t{3});
    for (const std::uint32_t i : t) append(out, i);
  }
  return out;
}

}  // namespace lsproj::io
