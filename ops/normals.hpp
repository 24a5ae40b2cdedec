// Oriented normals (spec §5.2): each point's direction from its self-projection, n = (p* - p) / |p* - p|,
// PCA of its final working set where p* = p, then orientation by propagation over a minimum spanning tree.
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/fast_lsp.hpp"
#include "engine/index.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"

#include <cstdint>
#include <vector>

namespace lsproj {

enum class NormalMethod {
  fit,         // the normal of the surface fitted to the final working set (Params::fit), at p*;
               // PCA of the working set where the fit kept the mean
  projection,  // the paper's: the self-projection's direction; PCA of the final working set where p* = p
  pca,         // PCA of the final working set for every point
};
enum class Orientation { none, mst };

struct NormalOptions {
  // The fitted surface's normal by default (docs/fit.md: perf/normals). The paper's projection
  // direction is 47-87 degrees off on noisy shapes (p* - p is dominated by the tangential offset of
  // the working set's mean).
  NormalMethod method = NormalMethod::fit;
  Orientation orient = Orientation::mst;
  std::size_t neighbours = 10;  // k of the neighbourhood graph; also the fewest points a PCA uses
};

struct NormalStats {
  std::size_t from_fit = 0;         // normals of the fitted surface
  std::size_t from_projection = 0;  // normals taken from p* - p
  std::size_t from_pca = 0;         // normals from a PCA (p* = p, or the pca method)
  std::size_t flipped = 0;          // normals the orientation turned round
  std::size_t components = 0;       // connected parts of the neighbourhood graph (one seed each)
};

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
std::vector<Vec3> estimate_normals(const CloudView& cloud, const ResolvedParams& params, const NormalOptions& options,
                                   const RunOptions& run, const SpatialIndex* index = nullptr, NormalStats* stats = nullptr,
                                   FastCounters* counters = nullptr);

// The plain baseline (Hoppe et al. 1992): PCA of each point and its k nearest neighbours, unoriented.
std::vector<Vec3> pca_normals(const CloudView& cloud, const Neighbours& graph, const RunOptions& run);

// Orients normals consistently: propagation along the minimum spanning tree of the symmetric k-nearest-
// neighbour graph, edge weights 1 - |n_i . n_j|, flipping n_j where n_i . n_j < 0; each connected part
// is seeded at its largest-z point, turned towards +z. Sequential and deterministic.
void orient_mst(const CloudView& cloud, const Neighbours& graph, std::vector<Vec3>& normals, NormalStats* stats = nullptr);

}  // namespace lsproj
