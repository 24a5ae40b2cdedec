// The spatial index of the fast path: a balanced k-d tree over a reordered copy of the SoA
// coordinates, so every node is one contiguous range, with per-node count, bounding box and moments.
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/point_normals.hpp"
#include "kernels/far_field.hpp"
#include "kernels/weights.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

namespace lsproj {

struct IndexNode {
  double lo[3], hi[3];  // bounding box of the node's points
  double sum[3];        // sum of (p_i - origin) over the node's points
  double scatter[6];    // sum of (p_i - mean)(p_i - mean)^T: xx, xy, xz, yy, yz, zz (far-field bounds)
  double
      spread;  // distance from the mean to the box's farthest corner, rounded up (bounds every |p_i - mean|)
  std::uint32_t begin = 0, end = 0;  // range in the reordered columns
  double third[10];  // sum of (p_i - mean)^(x3): xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz
                     // (third-order bounds)
  double fourth;     // bounds sum |p_i - mean|^4 (the fourth-order remainder)
};

// The points again in single precision, for pass 1's bounds (kernels::single_moments): leaf l's
// points p as fl32((p - anchor_l) * scale) from entry l * stride on, padded with kSinglePad.
struct SinglePoints {
  std::span<const float> x, y, z;
  std::size_t stride = 0;  // entries per leaf, a multiple of kernels::kSingleLanes
  double scale = 1.0;      // a power of two: the largest leaf extent scaled lies within [0.5, 1]
  std::span<const kernels::SingleLeaf> leaves;  // per leaf: its box, anchor, extent and first entry
  bool available = false;                       // false where the cloud's scale leaves float's range
};

class MappedBuffer;

class SpatialIndex {
 public:
  // Builds the tree in parallel (deterministically: the shape depends only on the point count,
  // splits are medians under the total order (coordinate, original index), each leaf's points in
  // index order, so every array is a function of the points alone and the out-of-core build
  // (engine/out_of_core/out_of_core_index.hpp) makes the same bytes). Leaves hold at most leaf_size points.
  // Pass 1 weighs near leaves exactly and bounds the rest, so the leaf size trades the near field's
  // work against the far field's (docs/fast-path.md: tuning).
  explicit SpatialIndex(const CloudView& cloud, std::size_t leaf_size = kDefaultLeafSize);
  static constexpr std::size_t kDefaultLeafSize = 128;

  std::size_t size() const { return x_.size(); }
  // Reordered coordinates; order()[k] is the original index of reordered point k.
  CloudView points() const { return {x_, y_, z_}; }
  std::span<const std::uint32_t> order() const { return order_; }
  const Vec3& origin() const { return origin_; }

  // Nodes in heap order: root 0, children of i at 2i + 1 and 2i + 2; leaves are the last level.
  std::span<const IndexNode> nodes() const { return nodes_; }
  bool is_leaf(std::size_t i) const { return i >= first_leaf_; }
  // The nodes' data as the far-field bound kernel reads it (kernels/far_field.hpp), in the same order.
  std::span<const kernels::NodeRecord> records() const { return records_; }
  std::size_t first_leaf() const { return first_leaf_; }
  SinglePoints single() const {
    return {xs_, ys_, zs_, single_stride_, single_scale_, single_leaves_, !xs_.empty()};
  }

  // Writes the index into `dir` (which must exist): its columns and node tables, as open() reads
  // them back; throws OutputError. The files are for this build of lsproj (their header says so).
  void save(const std::string& dir) const;
  // The index save() wrote into `dir`, its columns mapped read-only; throws InputError.
  static SpatialIndex open(const std::string& dir);

  // Whether the reordered columns live in mapped files (built out of core, or opened).
  bool out_of_core() const { return !mapped_.empty(); }
  // Drops the resident pages of the mapped columns (their data stays on disk); nothing in memory.
  void release_pages() const;
  // Resident pages of the mapped coordinate columns outside the points [begin, end) of the order
  // (0 in memory): what projecting that range's queries read of the rest, since the last release.
  std::size_t resident_pages_outside(std::uint32_t begin, std::uint32_t end) const;

  // The points' normals within `radius` (engine/point_normals.hpp), computed on the first call for
  // that radius and kept; in mapped files where the index's columns are. Safe to call concurrently.
  PointNormals point_normals(double radius) const;
  // Squared distance from q to the nearest point, computed exactly as the kernels compute it.
  double nearest_squared_distance(const double q[3]) const;
  // The same over points at a non-zero distance (duplicates of q skipped); +inf if there are none.
  double nearest_distinct_squared_distance(const double q[3]) const;

 private:
  friend class OutOfCoreIndexBuilder;
  SpatialIndex() = default;
  // A column of n values: in memory, or mapped in temp_dir_ where it is set.
  template <class T>
  std::span<T> allocate(std::size_t n);
  void build_records();
  void build_single();
  void fill_single(std::size_t first_leaf, std::size_t last_leaf);  // the float columns of those leaves
  template <class LeafMin>
  double nearest(const double q[3], LeafMin leaf_min) const;

  std::string temp_dir_;                               // empty: every column in memory
  std::vector<std::shared_ptr<void>> owners_;          // the columns' storage
  std::vector<std::shared_ptr<MappedBuffer>> mapped_;  // those of them that are mapped files
  struct NormalsCache {
    std::mutex mutex;
    double radius = 0.0;
    std::shared_ptr<void> storage;
    std::shared_ptr<MappedBuffer> mapped;  // the storage where it is a mapped file
    std::span<float> x, y, z;
    std::unique_ptr<LeafNormals> leaves;
  };
  std::shared_ptr<NormalsCache> normals_ = std::make_shared<NormalsCache>();
  std::span<double> x_, y_, z_;
  std::span<std::uint32_t> order_;
  std::span<IndexNode> nodes_;
  std::span<kernels::NodeRecord> records_;
  std::span<float> xs_, ys_, zs_;
  std::span<kernels::SingleLeaf> single_leaves_;
  std::size_t single_stride_ = 0;
  double single_scale_ = 1.0;
  std::size_t first_leaf_ = 0;
  Vec3 origin_ = Vec3::Zero();
};

// Mean of a non-empty node's points, relative to the index origin.
Vec3 node_mean(const IndexNode& n);
// Row and column of each scatter entry.
inline constexpr int kScatterRow[6] = {0, 0, 0, 1, 1, 2}, kScatterCol[6] = {0, 1, 2, 1, 2, 2};
// The entry of the pair (a, b) among them.
inline constexpr int kScatterIndex[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

// Squared distance from q to a node's box, nearest and farthest corner, per axis in the order the
// kernels sum distances (so a point of the box is never outside [min, max] after rounding).
// (Inline: the descents call them for every node they visit.)
inline double box_min_squared_distance(const IndexNode& n, const double q[3]) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double d = q[a] < n.lo[a] ? n.lo[a] - q[a] : q[a] > n.hi[a] ? q[a] - n.hi[a] : 0.0;
    d2 += d * d;
  }
  return d2;
}
inline double box_max_squared_distance(const IndexNode& n, const double q[3]) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double d = std::max(std::abs(q[a] - n.lo[a]), std::abs(n.hi[a] - q[a]));
    d2 += d * d;
  }
  return d2;
}
// Squared distance between a node's box and the box [lo, hi] (0 where they touch or overlap).
double box_to_box_squared_distance(const IndexNode& n, const Vec3& lo, const Vec3& hi);

}  // namespace lsproj
