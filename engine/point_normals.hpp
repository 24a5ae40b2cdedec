// Per-point normals of an index's points, for the fit's normal weights (engine/fit.hpp): the
// smallest principal axis of the points within a radius of each, with the weights
// (1 - d^2 / r^2)^2. They tell the facets of a crease apart where the noise is low: at a quarter
// of a spacing their angle error is about 2 degrees against creases of 5 to 23 degrees on the
// benchmark's meshes (docs/fit.md, "Normal weights").
#pragma once

#include <lsproj/cloud.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>

namespace lsproj {

class SpatialIndex;
struct IndexNode;

class LeafNormals;

// Unit normals in the index's order (the sign arbitrary: only the line counts), zero where the
// points within the radius span no plane or are fewer than kMinNormalPoints. A leaf's are computed
// the first time one of its points is asked for (ensure), so a job computes the normals of the
// points its queries' sets reach, and an out-of-core job does so within the pages of its piece.
struct PointNormals {
  std::span<const float> x, y, z;
  double radius = 0.0;
  const LeafNormals* leaves = nullptr;  // computes them; none: every normal is there already
  bool empty() const { return x.empty(); }
  // The normals at these ascending positions of the index's order (a set's, which keeps that
  // order), computed where they are not yet.
  void ensure(std::span<const std::uint32_t> at) const;
  void ensure_all() const;
};

inline constexpr std::size_t kMinNormalPoints = 6;

// The normals of an index's points at a radius, computed a leaf at a time on demand, from any
// number of threads at once: each leaf once, the same bits whichever thread computes it.
class LeafNormals {
 public:
  // What of the index the normals read (views of its storage, which outlives a moved index).
  struct Tree {
    std::span<const IndexNode> nodes;
    std::size_t first_leaf;
    CloudView points;
  };
  LeafNormals(const SpatialIndex& index, double radius, std::span<float> x, std::span<float> y,
              std::span<float> z);
  void ensure(std::span<const std::uint32_t> at) const;
  void ensure_all() const;

 private:
  struct Leaf {
    std::size_t node;
    std::uint32_t begin, end;  // its range of the index's order
  };
  Leaf leaf_of(std::uint32_t position) const;
  void ensure_leaf(std::size_t leaf) const;  // leaf: its number among the leaves
  void compute_leaf(std::size_t leaf) const;
  Tree index_;
  double radius_;
  std::span<float> x_, y_, z_;
  std::unique_ptr<std::atomic<std::uint8_t>[]> state_;  // per leaf: 0 to do, 1 being done, 2 done
};

}  // namespace lsproj
