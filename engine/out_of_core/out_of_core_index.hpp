// The spatial index of a cloud larger than memory: the same tree as SpatialIndex(cloud) builds in
// memory, node for node and byte for byte, with its columns in mapped temporary files. Its top
// levels are split by streamed exact selection of the median under (coordinate, original index),
// reading the spilled columns and rewriting nothing; one pass then scatters the points into their
// subtrees' ranges of the index's columns, and each subtree is built there as in memory. The node
// tables are mapped files too, their pages dropped with the columns'.
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/index.hpp"
#include "engine/out_of_core/temp_storage.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

namespace lsproj {

// The points of a cloud as they stream in, spilled to temporary files: columns in input order, which
// the index's build, the direct evaluation and the parameter estimates read.
class PointSpill {
 public:
  explicit PointSpill(std::string temp_dir);
  void add(const CloudView& chunk);  // throws std::invalid_argument past 2^32 - 1 points
  // Ends the spill: the columns mapped (input order).
  void finish();

  std::size_t size() const { return n_; }
  const Bounds& bounds() const { return bounds_; }
  CloudView columns() const;
  void release_pages() const;
  // The coordinates of the points [begin, end), read by offset (not faulted into the mapping).
  void read(std::size_t begin, std::size_t end, double* x, double* y, double* z) const;
  const std::string& temp_dir() const { return dir_; }

 private:
  std::string dir_;
  std::size_t n_ = 0;
  Bounds bounds_;
  TempFile col_files_[3];
  std::unique_ptr<TempWriter> col_writers_[3];
  MappedBuffer columns_[3];
};

// Bytes of an index's node tables (nodes, far-field records, single-precision leaf table), which
// an out-of-core index maps like its columns and pages with the subtrees that use them.
std::size_t index_table_bytes(std::size_t points, std::size_t leaf_size = SpatialIndex::kDefaultLeafSize);

struct OutOfCoreBuildStats {
  std::size_t subtrees = 0, streamed_levels = 0, selection_passes = 0;
};

struct OutOfCoreBuild {
  std::size_t subtree_points = std::size_t{1} << 22;  // the most points loaded at once
  std::size_t collect_limit = std::size_t{1} << 20;   // medians' candidates collected, at most, at once
  std::size_t leaf_size = SpatialIndex::kDefaultLeafSize;
  std::size_t scatter_counts = std::size_t{1} << 22;  // (block, subtree) counts the scatter keeps, at most
  std::function<void(std::size_t, std::size_t)> progress;  // (subtrees built, of how many)
};

// Builds the index of the spilled points (on the calling task arena).
SpatialIndex build_out_of_core_index(const PointSpill& spill, const OutOfCoreBuild& how,
                                     OutOfCoreBuildStats* stats = nullptr);

// The top-level subtrees of such an index, as ranges of the reordered columns: the units an
// out-of-core job projects one at a time (the whole index for subtree_points >= its size).
struct SubtreeRange {
  std::size_t node;
  std::uint32_t begin, end;
};
std::vector<SubtreeRange> top_subtrees(const SpatialIndex& index, std::size_t subtree_points);

}  // namespace lsproj
