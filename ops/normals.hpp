// Oriented normals (spec §5.2): each point's direction from its self-projection, n = (p* - p) / |p* - p|,
// PCA of its final working set where p* = p, then orientation by propagation over a minimum spanning tree.
#pragma once

#include <lsproj/cloud.hpp>
#include <lsproj/operations.hpp>
#include "engine/fast_path/fast_lsp.hpp"
#include "engine/index.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"

#include <cstdint>
#include <vector>

namespace lsproj {

// The k nearest neighbours of every point, itself excluded (duplicates of it are kept), row-major
// n x k with the nearest first; fewer than k points in the cloud give fewer columns (k = n - 1).
struct Neighbours {
  std::size_t k = 0;
  std::vector<std::uint32_t> index;
  std::span<const std::uint32_t> of(std::size_t i) const { return {index.data() + i * k, k}; }
};
Neighbours nearest_neighbours(const CloudView& cloud, std::size_t k, const RunOptions& run);

// Unit normal of a point set by PCA: the eigenvector of the smallest eigenvalue of the covariance,
// its sign chosen so that its largest component is positive. Zero for fewer than 3 points.
Vec3 pca_normal(const CloudView& cloud, std::span<const std::uint32_t> points);

// Normals of every cloud point as spec §5.2 describes (or PCA of the working set, by options), oriented.
std::vector<Vec3> estimate_normals(const CloudView& cloud, const EngineParams& params,
                                   const NormalOptions& options, const RunOptions& run,
                                   const SpatialIndex* index = nullptr, NormalStats* stats = nullptr,
                                   FastCounters* counters = nullptr);

// The plain baseline (Hoppe et al. 1992): PCA of each point and its k nearest neighbours, unoriented.
std::vector<Vec3> pca_normals(const CloudView& cloud, const Neighbours& graph, const RunOptions& run);

// Orients normals consistently: propagation along the minimum spanning tree of the symmetric k-nearest-
// neighbour graph, edge weights 1 - |n_i . n_j|, flipping n_j where n_i . n_j < 0; each connected part
// is seeded at its largest-z point, turned towards +z. Sequential and deterministic.
void orient_mst(const CloudView& cloud, const Neighbours& graph, std::vector<Vec3>& normals,
                NormalStats* stats = nullptr);

}  // namespace lsproj
