// Per-point normals of an index's points, for the fit's normal weights (engine/fit.hpp): the
// smallest principal axis of the points within a radius of each, with the weights
// (1 - d^2 / r^2)^2. They tell the facets of a crease apart where the noise is low: at a quarter
// of a spacing their angle error is about 2 degrees against creases of 5 to 23 degrees on the
// benchmark's meshes (docs/fit.md, "Normal weights").
#pragma once

#include <lsproj/cloud.hpp>

#include <cstdint>
#include <span>

namespace lsproj {

class SpatialIndex;

// Unit normals in the index's order (the sign arbitrary: only the line counts), zero where the
// points within the radius span no plane or are fewer than kMinNormalPoints.
struct PointNormals {
  std::span<const float> x, y, z;
  double radius = 0.0;
  bool empty() const { return x.empty(); }
};

inline constexpr std::size_t kMinNormalPoints = 6;

// Fills the columns (the index's size each) with the normal of every point of `index`.
void compute_point_normals(const SpatialIndex& index, double radius, std::span<float> x, std::span<float> y,
                           std::span<float> z);

}  // namespace lsproj
