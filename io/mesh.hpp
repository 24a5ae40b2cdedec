// A triangle mesh as binary little-endian PLY (vertex x, y, z as double; faces as uint32 index
// lists): the surface command's evaluation of the fitted patch, for viewing.
#pragma once

#include <lsproj/cloud.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace lsproj::io {

std::string mesh_ply(const std::vector<Vec3>& vertices,
                     const std::vector<std::array<std::uint32_t, 3>>& triangles);

}  // namespace lsproj::io
