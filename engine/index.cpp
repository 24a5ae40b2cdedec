#include "engine/index.hpp"

#include "engine/index_build.hpp"
#include "engine/out_of_core/temp_storage.hpp"
#include "kernels/multipole.hpp"
#include "kernels/weights.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace lsproj {

namespace {

// The mean to the box's farthest corner, per axis from the mean relative to the origin.
double corner_spread(const IndexNode& nd, const Vec3& origin) {
  const Vec3 mean = node_mean(nd);
  double spread2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double spread =
        std::max(std::abs(nd.lo[a] - origin[a] - mean[a]), std::abs(nd.hi[a] - origin[a] - mean[a]));
    spread2 += spread * spread;
  }
  return std::sqrt(spread2) * (1 + 1e-12);
}

using kernels::kThirdAxes;
using kernels::kThirdIndex;

// Spread, and the fourth-moment bound: the one computed, capped by spread^2 tr M (which also bounds it).
void finish_moments(IndexNode& nd, const Vec3& origin, double fourth) {
  if (nd.end == nd.begin) {
    nd.spread = nd.fourth = 0.0;
    return;
  }
  nd.spread = corner_spread(nd, origin);
  const double tr = nd.scatter[0] + nd.scatter[3] + nd.scatter[5];
  nd.fourth = std::min(fourth, nd.spread * nd.spread * tr * (1 + 1e-12));
}

// A node's box, sum and moments from its children's. About the node's mean, a child's offsets are
// a + d (d the child's mean from the node's, a its own offsets, sum a = 0):
//   scatter += M + n d d^T,   third += T + 3 sym(M d) + n d^(x3),
//   sum |a + d|^4 = S4 + 4 t . d + 4 d^T M d + 2 |d|^2 tr M + n |d|^4   (t_a = sum_b T_abb),
// the last padded for its rounding (|t| <= spread tr M bounds t and its rounding).
void merge_children(const IndexNode& l, const IndexNode& r, const Vec3& origin, IndexNode& nd) {
  for (int a = 0; a < 3; ++a) {
    nd.lo[a] = std::min(l.lo[a], r.lo[a]);
    nd.hi[a] = std::max(l.hi[a], r.hi[a]);
    nd.sum[a] = l.sum[a] + r.sum[a];
  }
  std::fill(nd.scatter, nd.scatter + 6, 0.0);
  std::fill(nd.third, nd.third + 10, 0.0);
  double fourth = 0.0, magnitude = 0.0;
  if (nd.end != nd.begin) {
    const Vec3 mean = node_mean(nd);
    for (const IndexNode* child : {&l, &r}) {
      if (child->end == child->begin) continue;
      const Vec3 d = node_mean(*child) - mean;
      const double cnt = static_cast<double>(child->end - child->begin);
      double m[3][3];
      for (int e = 0; e < 6; ++e)
        m[kScatterRow[e]][kScatterCol[e]] = m[kScatterCol[e]][kScatterRow[e]] = child->scatter[e];
      for (int e = 0; e < 6; ++e)
        nd.scatter[e] += child->scatter[e] + cnt * d[kScatterRow[e]] * d[kScatterCol[e]];
      for (int e = 0; e < 10; ++e) {
        const int i = kThirdAxes[e][0], j = kThirdAxes[e][1], k = kThirdAxes[e][2];
        nd.third[e] +=
            child->third[e] + m[i][j] * d[k] + m[i][k] * d[j] + m[j][k] * d[i] + cnt * d[i] * d[j] * d[k];
      }
      double td = 0.0, dmd = 0.0;
      for (int a = 0; a < 3; ++a) {
        td += (child->third[kThirdIndex[a][0][0]] + child->third[kThirdIndex[a][1][1]] +
               child->third[kThirdIndex[a][2][2]]) *
              d[a];
        for (int b = 0; b < 3; ++b) dmd += d[a] * m[a][b] * d[b];
      }
      const double tr = m[0][0] + m[1][1] + m[2][2], d2 = d.squaredNorm();
      fourth += child->fourth + 4.0 * td + 4.0 * dmd + 2.0 * d2 * tr + cnt * d2 * d2;
      magnitude += child->fourth + 4.0 * child->spread * tr * std::sqrt(d2) + 6.0 * d2 * tr + cnt * d2 * d2;
    }
  }
  finish_moments(nd, origin, fourth + 1e-12 * magnitude);
}
// A leaf's box, sums and moments from its points.
void summarize_leaf(IndexNode& nd, const CloudView& pts, const Vec3& origin) {
  const double* p[3] = {pts.x.data(), pts.y.data(), pts.z.data()};
  for (int a = 0; a < 3; ++a) {
    nd.lo[a] = std::numeric_limits<double>::infinity();
    nd.hi[a] = -std::numeric_limits<double>::infinity();
    nd.sum[a] = 0.0;
  }
  for (std::uint32_t k = nd.begin; k < nd.end; ++k)
    for (int a = 0; a < 3; ++a) {
      nd.lo[a] = std::min(nd.lo[a], p[a][k]);
      nd.hi[a] = std::max(nd.hi[a], p[a][k]);
      nd.sum[a] += p[a][k] - origin[a];
    }
  const Vec3 mean = node_mean(nd);
  std::fill(nd.scatter, nd.scatter + 6, 0.0);
  std::fill(nd.third, nd.third + 10, 0.0);
  nd.fourth = 0.0;
  for (std::uint32_t k = nd.begin; k < nd.end; ++k) {
    const double d[3] = {p[0][k] - origin[0] - mean[0], p[1][k] - origin[1] - mean[1],
                         p[2][k] - origin[2] - mean[2]};
    for (int e = 0; e < 6; ++e) nd.scatter[e] += d[kScatterRow[e]] * d[kScatterCol[e]];
    for (int e = 0; e < 10; ++e)
      nd.third[e] += d[kThirdAxes[e][0]] * d[kThirdAxes[e][1]] * d[kThirdAxes[e][2]];
    const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    nd.fourth += d2 * d2;
  }
  finish_moments(nd, origin, nd.fourth * (1 + 1e-12));
}

}  // namespace

namespace detail {

std::size_t tree_depth(std::size_t n, std::size_t leaf_size) {
  std::size_t depth = 0;
  while ((n + (std::size_t{1} << depth) - 1) >> depth > leaf_size) ++depth;
  return depth;
}

int split_axis(const double lo[3], const double hi[3]) {
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
  return axis;
}

void split_subtree(const SplitPoints& pts, std::span<std::uint32_t> perm, std::size_t node,
                   std::uint32_t base, std::size_t first_leaf, std::span<IndexNode> nodes) {
  std::uint32_t* order = perm.data();
  const auto by_id = [&](std::uint32_t a, std::uint32_t b) { return pts.id(a) < pts.id(b); };
  auto split = [&](auto&& self, std::size_t i, std::uint32_t begin, std::uint32_t end) -> void {
    nodes[i].begin = base + begin;
    nodes[i].end = base + end;
    if (i >= first_leaf) {
      std::sort(order + begin, order + end, by_id);
      return;
    }
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = pts.coord(a, order[begin]);
    for (std::uint32_t k = begin; k < end; ++k)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], pts.coord(a, order[k]));
        hi[a] = std::max(hi[a], pts.coord(a, order[k]));
      }
    const std::uint32_t mid = split_position(begin, end);
    const int axis = split_axis(lo, hi);
    std::nth_element(order + begin, order + mid, order + end, [&](std::uint32_t a, std::uint32_t b) {
      const double ca = pts.coord(axis, a), cb = pts.coord(axis, b);
      return ca < cb || (ca == cb && pts.id(a) < pts.id(b));
    });
    if (end - begin > 65536) {
      tbb::parallel_invoke([&] { self(self, 2 * i + 1, begin, mid); },
                           [&] { self(self, 2 * i + 2, mid, end); });
    } else {
      self(self, 2 * i + 1, begin, mid);
      self(self, 2 * i + 2, mid, end);
    }
  };
  split(split, node, 0, static_cast<std::uint32_t>(perm.size()));
}

void merge_above(std::span<IndexNode> nodes, std::size_t root, std::size_t level_first, const Vec3& origin) {
  // The subtree's inner levels as ranges of heap ids, root first.
  std::vector<std::pair<std::size_t, std::size_t>> levels;
  for (std::size_t first = root, count = 1; first < level_first; first = 2 * first + 1, count *= 2)
    levels.emplace_back(first, count);
  for (std::size_t l = levels.size(); l-- > 0;)
    for (std::size_t i = levels[l].first; i < levels[l].first + levels[l].second; ++i)
      merge_children(nodes[2 * i + 1], nodes[2 * i + 2], origin, nodes[i]);
}

void summarize_subtree(std::span<IndexNode> nodes, std::size_t root, std::size_t first_leaf,
                       const CloudView& reordered, const Vec3& origin) {
  std::size_t first = root, count = 1;
  while (first < first_leaf) {
    first = 2 * first + 1;
    count *= 2;
  }
  tbb::parallel_for(first, first + count,
                    [&](std::size_t i) { summarize_leaf(nodes[i], reordered, origin); });
  merge_above(nodes, root, first_leaf, origin);
}

}  // namespace detail

using namespace detail;

namespace {

// Nodes (or leaves) between the drops of an out-of-core index's pages where a pass walks them all.
constexpr std::size_t kReleaseNodes = std::size_t{1} << 16;

// A column of n values: in memory, or a mapped file in temp_dir where it is set (`mapped` then
// holds it too).
template <class T>
struct Column {
  std::shared_ptr<void> owner;
  std::shared_ptr<MappedBuffer> mapped;
  std::span<T> values;
};
template <class T>
Column<T> make_column(const std::string& temp_dir, std::size_t n) {
  if (temp_dir.empty()) {
    auto v = std::make_shared<std::vector<T>>(n);
    return {v, nullptr, {v->data(), n}};
  }
  auto m = std::make_shared<MappedBuffer>(temp_dir, std::max<std::size_t>(1, n) * sizeof(T));
  return {m, m, m->as<T>(n)};
}

}  // namespace

template <class T>
std::span<T> SpatialIndex::allocate(std::size_t n) {
  Column<T> c = make_column<T>(temp_dir_, n);
  owners_.push_back(c.owner);
  if (c.mapped) mapped_.push_back(c.mapped);
  return c.values;
}

PointNormals SpatialIndex::point_normals(double radius) const {
  NormalsCache& c = *normals_;
  const std::lock_guard lock(c.mutex);
  if (c.radius != radius || c.x.size() != size()) {
    const std::size_t n = size();
    float* all = nullptr;
    if (temp_dir_.empty()) {  // left unwritten until a leaf's are computed: untouched pages cost nothing
      auto storage = std::shared_ptr<float[]>(new float[3 * n]);
      all = storage.get();
      c.storage = storage;
      c.mapped.reset();
    } else {
      Column<float> column = make_column<float>(temp_dir_, 3 * n);
      all = column.values.data();
      c.storage = column.owner;
      c.mapped = column.mapped;
    }
    c.x = {all, n};
    c.y = {all + n, n};
    c.z = {all + 2 * n, n};
    c.leaves = std::make_unique<LeafNormals>(*this, radius, c.x, c.y, c.z);
    c.radius = radius;
    // In memory every point is at hand and one parallel pass is the cheapest; a mapped index (out of
    // core, or a plan's part) computes only the leaves its queries reach, within their pages.
    if (!out_of_core()) c.leaves->ensure_all();
  }
  return {c.x, c.y, c.z, c.radius, out_of_core() ? c.leaves.get() : nullptr};
}

void SpatialIndex::release_pages() const {
  for (const auto& m : mapped_) m->release();
  const std::lock_guard lock(normals_->mutex);
  if (normals_->mapped) normals_->mapped->release();
}

std::size_t SpatialIndex::resident_pages_outside(std::uint32_t begin, std::uint32_t end) const {
  if (!out_of_core()) return 0;
  std::size_t pages = 0;
  for (const std::span<double>& c : {x_, y_, z_})
    pages += resident_pages(c.data(), c.data() + begin) + resident_pages(c.data() + end, c.data() + c.size());
  return pages;
}

SpatialIndex::SpatialIndex(const CloudView& cloud, std::size_t leaf_size) {
  const std::size_t n = cloud.size();
  if (n == 0) throw std::invalid_argument("cannot index an empty cloud");
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("the index holds at most 2^32 - 1 points");
  leaf_size = std::max<std::size_t>(1, leaf_size);
  const std::size_t depth = tree_depth(n, leaf_size);
  first_leaf_ = (std::size_t{1} << depth) - 1;
  nodes_ = allocate<IndexNode>((std::size_t{1} << (depth + 1)) - 1);

  Bounds b;
  b.min = b.max = cloud.point(0);
  for (std::size_t i = 1; i < n; ++i) {
    b.min = b.min.cwiseMin(cloud.point(i));
    b.max = b.max.cwiseMax(cloud.point(i));
  }
  origin_ = (b.min + b.max) / 2;

  order_ = allocate<std::uint32_t>(n);
  std::iota(order_.begin(), order_.end(), 0u);
  // The columns may be strided (interleaved points read in place): they must share one stride.
  if (cloud.y.stride() != cloud.x.stride() || cloud.z.stride() != cloud.x.stride())
    throw std::invalid_argument("the coordinate columns of a cloud must share one stride");
  split_subtree(
      {{cloud.x.first_value(), cloud.y.first_value(), cloud.z.first_value()}, nullptr, cloud.x.stride()},
      order_, 0, 0, first_leaf_, nodes_);

  x_ = allocate<double>(n);
  y_ = allocate<double>(n);
  z_ = allocate<double>(n);
  tbb::parallel_for(std::size_t{0}, n, std::size_t{4096}, [&](std::size_t start) {
    for (std::size_t k = start; k < std::min(n, start + 4096); ++k) {
      x_[k] = cloud.x[order_[k]];
      y_[k] = cloud.y[order_[k]];
      z_[k] = cloud.z[order_[k]];
    }
  });
  summarize_subtree(nodes_, 0, first_leaf_, points(), origin_);
  build_records();
  build_single();
}

void SpatialIndex::build_single() {
  const std::size_t leaves = nodes_.size() - first_leaf_;
  single_leaves_ = allocate<kernels::SingleLeaf>(leaves);
  std::size_t widest = 0;
  double largest = 0.0;
  for (std::size_t l = 0; l < leaves; ++l) {
    if (out_of_core() && l % kReleaseNodes == kReleaseNodes - 1) release_pages();
    const IndexNode& nd = nodes_[first_leaf_ + l];
    kernels::SingleLeaf& leaf = single_leaves_[l];
    leaf.node = static_cast<std::uint32_t>(first_leaf_ + l);
    widest = std::max<std::size_t>(widest, nd.end - nd.begin);
    if (nd.end == nd.begin) continue;
    double e2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      leaf.lo[a] = nd.lo[a];
      leaf.hi[a] = nd.hi[a];
      leaf.anchor[a] = 0.5 * nd.lo[a] + 0.5 * nd.hi[a];
      const double reach = std::max(nd.hi[a] - leaf.anchor[a], leaf.anchor[a] - nd.lo[a]);
      e2 += reach * reach;
    }
    leaf.extent2 = e2 * (1 + 1e-12);
    largest = std::max(largest, std::sqrt(leaf.extent2));
  }
  // Far outside float's range the bounds' analysis (kernels/weights.cpp) would not hold: leave
  // such clouds to the double kernels.
  if (!(largest <= 1e250 && (largest == 0.0 || largest >= 1e-250)) || widest == 0) return;
  single_scale_ = largest > 0.0 ? std::ldexp(1.0, -std::ilogb(largest) - 1) : 1.0;
  single_stride_ = (widest + kernels::kSingleLanes - 1) / kernels::kSingleLanes * kernels::kSingleLanes;
  if (leaves * single_stride_ >
      std::numeric_limits<std::uint32_t>::max()) {  // entries are numbered in 32 bits
    single_stride_ = 0;
    return;
  }
  for (std::size_t l = 0; l < leaves; ++l)
    single_leaves_[l].begin = static_cast<std::uint32_t>(l * single_stride_);
  xs_ = allocate<float>(leaves * single_stride_);
  ys_ = allocate<float>(leaves * single_stride_);
  zs_ = allocate<float>(leaves * single_stride_);
  // Leaf by leaf, a bounded span of them at a time (an out-of-core index drops the pages in between).
  const std::size_t span =
      out_of_core() ? std::max<std::size_t>(1, (std::size_t{64} << 20) / (single_stride_ * 36)) : leaves;
  for (std::size_t first = 0; first < leaves; first += span) {
    fill_single(first, std::min(leaves, first + span));
    release_pages();
  }
}

void SpatialIndex::fill_single(std::size_t first, std::size_t last) {
  const double* p[3] = {x_.data(), y_.data(), z_.data()};
  float* out[3] = {xs_.data(), ys_.data(), zs_.data()};
  tbb::parallel_for(first, last, [&](std::size_t l) {
    const IndexNode& nd = nodes_[first_leaf_ + l];
    const kernels::SingleLeaf& leaf = single_leaves_[l];
    for (int a = 0; a < 3; ++a) std::fill_n(out[a] + leaf.begin, single_stride_, kernels::kSinglePad);
    for (std::uint32_t k = nd.begin; k < nd.end; ++k)
      for (int a = 0; a < 3; ++a)
        out[a][leaf.begin + (k - nd.begin)] = static_cast<float>((p[a][k] - leaf.anchor[a]) * single_scale_);
  });
}

void SpatialIndex::build_records() {
  records_ = allocate<kernels::NodeRecord>(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (out_of_core() && i % kReleaseNodes == kReleaseNodes - 1) release_pages();
    const IndexNode& nd = nodes_[i];
    kernels::NodeRecord& r = records_[i];
    r.count = static_cast<double>(nd.end - nd.begin);
    r.spread = nd.spread;
    const Vec3 mean = nd.end == nd.begin ? Vec3::Zero() : node_mean(nd);
    for (int a = 0; a < 3; ++a) {
      r.lo[a] = nd.lo[a];
      r.hi[a] = nd.hi[a];
      r.mean[a] = mean[a];
      r.origin_reach += std::max(std::abs(nd.lo[a] - origin_[a]), std::abs(nd.hi[a] - origin_[a]));
    }
    std::copy(nd.scatter, nd.scatter + 6, r.scatter);
    std::copy(nd.third, nd.third + 10, r.third);
    r.fourth = nd.fourth;
  }
}

Vec3 node_mean(const IndexNode& n) {
  const double cnt = static_cast<double>(n.end - n.begin);
  return Vec3(n.sum[0], n.sum[1], n.sum[2]) / cnt;
}

double box_to_box_squared_distance(const IndexNode& n, const Vec3& lo, const Vec3& hi) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double gap = std::max({n.lo[a] - hi[a], lo[a] - n.hi[a], 0.0});
    d2 += gap * gap;
  }
  return d2;
}

template <class LeafMin>
double SpatialIndex::nearest(const double q[3], LeafMin leaf_min) const {
  double best = std::numeric_limits<double>::infinity();
  // Depth-first, nearer child first, pruning boxes that cannot hold a nearer point; each entry
  // carries its box distance, computed once by its parent.
  struct Entry {
    std::size_t node;
    double d2;
  };
  Entry stack[64];
  std::size_t top = 0;
  stack[top++] = {0, box_min_squared_distance(nodes_[0], q)};
  while (top) {
    const Entry e = stack[--top];
    const IndexNode& nd = nodes_[e.node];
    if (nd.begin == nd.end || e.d2 > best) continue;
    if (is_leaf(e.node)) {
      best = std::min(best, leaf_min(nd.begin, nd.end - nd.begin));
      continue;
    }
    const std::size_t l = 2 * e.node + 1, r = l + 1;
    const double dl = box_min_squared_distance(nodes_[l], q), dr = box_min_squared_distance(nodes_[r], q);
    stack[top++] = dl <= dr ? Entry{r, dr} : Entry{l, dl};
    stack[top++] = dl <= dr ? Entry{l, dl} : Entry{r, dr};
  }
  return best;
}

double SpatialIndex::nearest_squared_distance(const double q[3]) const {
  return nearest(q, [&](std::size_t begin, std::size_t len) {
    return kernels::min_squared_distance({x_.data() + begin, len}, {y_.data() + begin, len},
                                         {z_.data() + begin, len}, q);
  });
}

double SpatialIndex::nearest_distinct_squared_distance(const double q[3]) const {
  return nearest(q, [&](std::size_t begin, std::size_t len) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = begin; k < begin + len; ++k) {
      const double dx = x_[k] - q[0], dy = y_[k] - q[1], dz = z_[k] - q[2];
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 > 0.0) best = std::min(best, d2);
    }
    return best;
  });
}

}  // namespace lsproj
