#include "engine/out_of_core/out_of_core_index.hpp"

#include "engine/index_build.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace lsproj {

namespace {

// A spilled point: its coordinates and original index, as the splits stream them.
struct PointRecord {
  double c[3];
  std::uint32_t id, pad;
};
static_assert(sizeof(PointRecord) == 32);

constexpr std::size_t kChunkRecords = std::size_t{1} << 16;
constexpr std::size_t kBins = std::size_t{1} << 16;

// The splits' total order: coordinate along the axis, then original index.
struct Key {
  double c;
  std::uint32_t id;
  bool operator<(const Key& o) const { return c < o.c || (c == o.c && id < o.id); }
  bool operator<=(const Key& o) const { return !(o < *this); }
};

// Calls f(record) for the records [begin, end) of a file, in order, a chunk at a time.
template <class F>
void for_each_record(const TempFile& file, std::uint64_t begin, std::uint64_t end,
                     std::vector<PointRecord>& buf, F&& f) {
  buf.resize(kChunkRecords);
  for (std::uint64_t at = begin; at < end; at += kChunkRecords) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(kChunkRecords, end - at));
    file.read_at(at * sizeof(PointRecord), buf.data(), n * sizeof(PointRecord));
    for (std::size_t k = 0; k < n; ++k) f(buf[k]);
  }
}

struct Segment {
  std::size_t node;
  std::uint32_t begin, end;
  double lo[3], hi[3];
};

}  // namespace

class OutOfCoreIndexBuilder {
 public:
  OutOfCoreIndexBuilder(PointSpill& spill, const OutOfCoreBuild& how, OutOfCoreBuildStats& stats)
      : spill_(spill),
        subtree_points_(std::max<std::size_t>(1, how.subtree_points)),
        collect_limit_(std::max<std::size_t>(2, how.collect_limit)),
        progress_(how.progress),
        stats_(stats) {
    const std::size_t leaf_size = how.leaf_size;
    const std::size_t n = spill.size();
    if (n == 0) throw std::invalid_argument("cannot index an empty cloud");
    ix_.temp_dir_ = spill.temp_dir();
    depth_ = detail::tree_depth(n, std::max<std::size_t>(1, leaf_size));
    ix_.first_leaf_ = (std::size_t{1} << depth_) - 1;
    ix_.nodes_.resize((std::size_t{1} << (depth_ + 1)) - 1);
    ix_.origin_ = (spill.bounds().min + spill.bounds().max) / 2;
  }

  SpatialIndex build() {
    const std::size_t n = spill_.size();
    ix_.order_ = ix_.allocate<std::uint32_t>(n);
    ix_.x_ = ix_.allocate<double>(n);
    ix_.y_ = ix_.allocate<double>(n);
    ix_.z_ = ix_.allocate<double>(n);
    std::size_t top = 0;
    while (top < depth_ && ((n + (std::size_t{1} << top) - 1) >> top) > subtree_points_) ++top;
    Segment root{0, 0, static_cast<std::uint32_t>(n), {}, {}};
    for (int a = 0; a < 3; ++a) {
      root.lo[a] = spill_.bounds().min[a];
      root.hi[a] = spill_.bounds().max[a];
    }
    std::vector<Segment> level{root};
    TempFile current = std::move(spill_.records_);
    if (top > 0) {
      TempFile other(spill_.temp_dir(), current.size());
      for (std::size_t d = 0; d < top; ++d) {
        std::vector<Segment> next;
        for (const Segment& s : level) split(current, other, s, next);
        std::swap(current, other);
        level = std::move(next);
        ++stats_.streamed_levels;
      }
    }
    for (std::size_t k = 0; k < level.size(); ++k) {
      build_subtree(current, level[k]);
      if (progress_) progress_(k + 1, level.size());
    }
    detail::merge_above(ix_.nodes_, 0, (std::size_t{1} << top) - 1, ix_.origin_);
    ix_.build_records();
    ix_.build_single();
    ix_.release_pages();
    return std::move(ix_);
  }

 private:
  // One node of the streamed levels: its median by exact selection, its points partitioned into
  // the other file at the same ranges, its children's boxes.
  void split(const TempFile& from, TempFile& to, const Segment& s, std::vector<Segment>& next) {
    ix_.nodes_[s.node].begin = s.begin;
    ix_.nodes_[s.node].end = s.end;
    const int axis = detail::split_axis(s.lo, s.hi);
    const std::uint32_t mid = s.begin + (s.end - s.begin) / 2;
    const Key median = select(from, s, axis, mid - s.begin);
    Segment left{2 * s.node + 1, s.begin, mid, {}, {}}, right{2 * s.node + 2, mid, s.end, {}, {}};
    for (Segment* c : {&left, &right})
      for (int a = 0; a < 3; ++a) {
        c->lo[a] = std::numeric_limits<double>::infinity();
        c->hi[a] = -std::numeric_limits<double>::infinity();
      }
    TempWriter lw(to, std::uint64_t{s.begin} * sizeof(PointRecord)),
        rw(to, std::uint64_t{mid} * sizeof(PointRecord));
    std::uint64_t left_count = 0;
    for_each_record(from, s.begin, s.end, buf_, [&](const PointRecord& r) {
      const bool is_left = Key{r.c[axis], r.id} < median;
      Segment& c = is_left ? left : right;
      for (int a = 0; a < 3; ++a) {
        c.lo[a] = std::min(c.lo[a], r.c[a]);
        c.hi[a] = std::max(c.hi[a], r.c[a]);
      }
      (is_left ? lw : rw).append(&r, sizeof r);
      left_count += is_left;
    });
    lw.flush();
    rw.flush();
    if (left_count != mid - s.begin) throw std::logic_error("out-of-core split: the median's rank is off");
    next.push_back(left);
    next.push_back(right);
  }

  // The key of rank `rank` among the segment's points: histogram passes narrow a key interval that
  // holds it (by coordinate, or by index where the coordinates in it are all equal) until it holds
  // few enough points to collect and select from in memory.
  Key select(const TempFile& from, const Segment& s, int axis, std::uint64_t rank) {
    Key lo{s.lo[axis], 0}, hi{s.hi[axis], std::numeric_limits<std::uint32_t>::max()};
    std::uint64_t count = s.end - s.begin;
    std::vector<std::uint64_t> bins(kBins);
    std::vector<Key> bin_lo(kBins), bin_hi(kBins);
    while (count > collect_limit_) {
      ++stats_.selection_passes;
      std::fill(bins.begin(), bins.end(), 0);
      const bool by_id = lo.c == hi.c;
      const double c_lo = lo.c, c_width = hi.c - lo.c;
      const double id_lo = lo.id, id_width = static_cast<double>(hi.id) - lo.id + 1.0;
      for_each_record(from, s.begin, s.end, buf_, [&](const PointRecord& r) {
        const Key k{r.c[axis], r.id};
        if (k < lo || hi < k) return;
        const double f = by_id ? (k.id - id_lo) / id_width : (k.c - c_lo) / c_width;
        const std::size_t b = std::min(kBins - 1, static_cast<std::size_t>(std::max(0.0, f) * kBins));
        if (bins[b]++ == 0) {
          bin_lo[b] = bin_hi[b] = k;
        } else {
          bin_lo[b] = std::min(bin_lo[b], k);
          bin_hi[b] = std::max(bin_hi[b], k, [](const Key& a, const Key& c) { return a < c; });
        }
      });
      std::size_t b = 0;
      while (rank >= bins[b]) rank -= bins[b++];
      lo = bin_lo[b];
      hi = bin_hi[b];
      count = bins[b];
    }
    ++stats_.selection_passes;
    std::vector<Key> keys;
    keys.reserve(count);
    for_each_record(from, s.begin, s.end, buf_, [&](const PointRecord& r) {
      const Key k{r.c[axis], r.id};
      if (lo <= k && k <= hi) keys.push_back(k);
    });
    std::nth_element(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(rank), keys.end());
    return keys[rank];
  }

  // A subtree below the streamed levels, loaded and built as in memory into the mapped columns.
  void build_subtree(const TempFile& from, const Segment& s) {
    ++stats_.subtrees;
    const std::size_t n = s.end - s.begin;
    std::vector<double> x(n), y(n), z(n);
    std::vector<std::uint32_t> id(n), perm(n);
    std::size_t k = 0;
    for_each_record(from, s.begin, s.end, buf_, [&](const PointRecord& r) {
      x[k] = r.c[0];
      y[k] = r.c[1];
      z[k] = r.c[2];
      id[k++] = r.id;
    });
    std::iota(perm.begin(), perm.end(), 0u);
    detail::split_subtree({{x.data(), y.data(), z.data()}, id.data()}, perm, s.node, s.begin, ix_.first_leaf_,
                          ix_.nodes_);
    for (std::size_t j = 0; j < n; ++j) {
      ix_.x_[s.begin + j] = x[perm[j]];
      ix_.y_[s.begin + j] = y[perm[j]];
      ix_.z_[s.begin + j] = z[perm[j]];
      ix_.order_[s.begin + j] = id[perm[j]];
    }
    detail::summarize_subtree(ix_.nodes_, s.node, ix_.first_leaf_, ix_.points(), ix_.origin_);
    ix_.release_pages();
  }

  PointSpill& spill_;
  std::size_t subtree_points_, collect_limit_;
  std::function<void(std::size_t, std::size_t)> progress_;
  OutOfCoreBuildStats& stats_;
  std::size_t depth_ = 0;
  SpatialIndex ix_;
  std::vector<PointRecord> buf_;
};

PointSpill::PointSpill(std::string temp_dir)
    : dir_(std::move(temp_dir)),
      records_(dir_, 0),
      col_files_{TempFile(dir_, 0), TempFile(dir_, 0), TempFile(dir_, 0)} {
  record_writer_ = std::make_unique<TempWriter>(records_, 0);
  for (int a = 0; a < 3; ++a) col_writers_[a] = std::make_unique<TempWriter>(col_files_[a], 0);
}

void PointSpill::add(const CloudView& chunk) {
  if (chunk.size() > std::numeric_limits<std::uint32_t>::max() - n_)
    throw std::invalid_argument("the index holds at most 2^32 - 1 points");
  for (std::size_t k = 0; k < chunk.size(); ++k) {
    const Vec3 p = chunk.point(k);
    if (n_ + k == 0) {
      bounds_.min = bounds_.max = p;
      bounds_.empty = false;
    }
    bounds_.min = bounds_.min.cwiseMin(p);
    bounds_.max = bounds_.max.cwiseMax(p);
    const PointRecord r{{p.x(), p.y(), p.z()}, static_cast<std::uint32_t>(n_ + k), 0};
    record_writer_->append(&r, sizeof r);
  }
  col_writers_[0]->append(chunk.x.data(), chunk.size() * sizeof(double));
  col_writers_[1]->append(chunk.y.data(), chunk.size() * sizeof(double));
  col_writers_[2]->append(chunk.z.data(), chunk.size() * sizeof(double));
  n_ += chunk.size();
}

void PointSpill::finish() {
  record_writer_->flush();
  for (int a = 0; a < 3; ++a) {
    col_writers_[a]->flush();
    columns_[a] = MappedBuffer(std::move(col_files_[a]), n_ * sizeof(double));
  }
}

CloudView PointSpill::columns() const {
  return {columns_[0].as<const double>(n_), columns_[1].as<const double>(n_),
          columns_[2].as<const double>(n_)};
}

void PointSpill::release_pages() const {
  for (const auto& c : columns_) c.release();
}

std::size_t resident_index_bytes(std::size_t points, std::size_t leaf_size) {
  const std::size_t depth =
      detail::tree_depth(std::max<std::size_t>(1, points), std::max<std::size_t>(1, leaf_size));
  const std::size_t nodes = (std::size_t{2} << depth) - 1, leaves = std::size_t{1} << depth;
  return nodes * (sizeof(IndexNode) + sizeof(kernels::NodeRecord)) + leaves * sizeof(kernels::SingleLeaf);
}

SpatialIndex build_out_of_core_index(PointSpill& spill, const OutOfCoreBuild& how,
                                     OutOfCoreBuildStats* stats) {
  OutOfCoreBuildStats local;
  return OutOfCoreIndexBuilder(spill, how, stats ? *stats : local).build();
}

std::vector<SubtreeRange> top_subtrees(const SpatialIndex& index, std::size_t subtree_points) {
  std::vector<SubtreeRange> out;
  const auto& nodes = index.nodes();
  std::vector<std::size_t> stack{0};
  while (!stack.empty()) {  // depth first, left to right: the ranges in column order
    const std::size_t i = stack.back();
    stack.pop_back();
    if (nodes[i].end - nodes[i].begin <= subtree_points || index.is_leaf(i)) {
      out.push_back({i, nodes[i].begin, nodes[i].end});
      continue;
    }
    stack.push_back(2 * i + 2);
    stack.push_back(2 * i + 1);
  }
  return out;
}

}  // namespace lsproj
