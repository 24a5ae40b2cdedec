#include "engine/out_of_core/out_of_core_index.hpp"

#include "engine/index_build.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace lsproj {

namespace {

constexpr std::size_t kChunkPoints = std::size_t{1} << 16;
// Histogram bins of one selection pass, over all the nodes it selects in; a node gets at least
// kLeastBins, so a level of more nodes than kAllBins / kLeastBins is selected in groups.
constexpr std::size_t kAllBins = std::size_t{1} << 16;
constexpr std::size_t kLeastBins = std::size_t{1} << 8;

// The splits' total order: coordinate along the axis, then original index.
struct Key {
  double c;
  std::uint32_t id;
  bool operator<(const Key& o) const { return c < o.c || (c == o.c && id < o.id); }
  bool operator<=(const Key& o) const { return !(o < *this); }
};

struct Segment {
  std::size_t node;
  std::uint32_t begin, end;
  double lo[3], hi[3];
};

struct Split {
  int axis = 0;
  Key median{};
};

// A node's median in the making: the key interval that holds it and its rank there.
struct Selection {
  int axis;
  Key lo, hi;
  std::uint64_t count, rank;
};

// Consecutive spilled points read into memory.
struct SpillChunk {
  std::size_t begin = 0, end = 0;
  std::vector<double> c[3];
  void read(const PointSpill& spill, std::size_t from, std::size_t to) {
    begin = from;
    end = to;
    for (auto& v : c) v.resize(to - from);
    spill.read(from, to, c[0].data(), c[1].data(), c[2].data());
  }
  void point(std::size_t i, double p[3]) const {
    for (int a = 0; a < 3; ++a) p[a] = c[a][i - begin];
  }
};

// Counts of keys in bins, with each bin's least and greatest key.
struct Histogram {
  std::vector<std::uint64_t> count;
  std::vector<Key> lo, hi;
  explicit Histogram(std::size_t bins) : count(bins), lo(bins), hi(bins) {}
  void add(std::size_t b, const Key& k) { add(b, 1, k, k); }
  // n keys from `least` to `greatest` into bin b.
  void add(std::size_t b, std::uint64_t n, const Key& least, const Key& greatest) {
    lo[b] = count[b] == 0 ? least : std::min(lo[b], least);
    hi[b] = count[b] == 0 ? greatest : std::max(hi[b], greatest);
    count[b] += n;
  }
  template <class Parts>
  static Histogram merged(const Parts& parts, std::size_t bins) {
    Histogram all(bins);
    for (const Histogram& h : parts)
      for (std::size_t b = 0; b < bins; ++b)
        if (h.count[b] > 0) all.add(b, h.count[b], h.lo[b], h.hi[b]);
    return all;
  }
};

}  // namespace

class OutOfCoreIndexBuilder {
 public:
  OutOfCoreIndexBuilder(const PointSpill& spill, const OutOfCoreBuild& how, OutOfCoreBuildStats& stats)
      : spill_(spill),
        subtree_points_(std::max<std::size_t>(1, how.subtree_points)),
        collect_limit_(std::max<std::size_t>(2, how.collect_limit)),
        scatter_counts_(std::max<std::size_t>(1, how.scatter_counts)),
        progress_(how.progress),
        stats_(stats) {
    const std::size_t leaf_size = how.leaf_size;
    const std::size_t n = spill.size();
    if (n == 0) throw std::invalid_argument("cannot index an empty cloud");
    ix_.temp_dir_ = spill.temp_dir();
    depth_ = detail::tree_depth(n, std::max<std::size_t>(1, leaf_size));
    ix_.first_leaf_ = (std::size_t{1} << depth_) - 1;
    ix_.nodes_ = ix_.allocate<IndexNode>((std::size_t{1} << (depth_ + 1)) - 1);
    ix_.origin_ = (spill.bounds().min + spill.bounds().max) / 2;
  }

  SpatialIndex build() {
    const std::size_t n = spill_.size();
    ix_.order_ = ix_.allocate<std::uint32_t>(n);
    ix_.x_ = ix_.allocate<double>(n);
    ix_.y_ = ix_.allocate<double>(n);
    ix_.z_ = ix_.allocate<double>(n);
    for (int c = 0; c < 4; ++c) columns_[c] = ix_.mapped_[ix_.mapped_.size() - 4 + c].get();
    std::size_t top = 0;
    while (top < depth_ && ((n + (std::size_t{1} << top) - 1) >> top) > subtree_points_) ++top;
    Segment root{0, 0, static_cast<std::uint32_t>(n), {}, {}};
    for (int a = 0; a < 3; ++a) {
      root.lo[a] = spill_.bounds().min[a];
      root.hi[a] = spill_.bounds().max[a];
    }
    splits_.resize((std::size_t{1} << top) - 1);
    std::vector<Segment> level{root};
    for (std::size_t d = 0; d < top; ++d) {
      if (d > 0) measure_boxes(level, d);
      select_medians(level, d);
      level = children(level);
      ++stats_.streamed_levels;
    }
    scatter(level, top);
    for (std::size_t k = 0; k < level.size(); ++k) {
      build_subtree(level[k]);
      if (progress_) progress_(k + 1, level.size());
    }
    detail::merge_above(ix_.nodes_, 0, (std::size_t{1} << top) - 1, ix_.origin_);
    ix_.build_records();
    ix_.build_single();
    ix_.release_pages();
    return std::move(ix_);
  }

 private:
  // Calls f(chunk) for the chunks of the spilled points, in parallel, each read into a buffer of
  // the thread's (by offset: no pages of the spill are faulted in).
  template <class F>
  void for_each_chunk(F&& f) const {
    const std::size_t n = spill_.size();
    tbb::enumerable_thread_specific<SpillChunk> local;
    tbb::parallel_for(std::size_t{0}, (n + kChunkPoints - 1) / kChunkPoints, [&](std::size_t c) {
      SpillChunk& chunk = local.local();
      chunk.read(spill_, c * kChunkPoints, std::min(n, (c + 1) * kChunkPoints));
      f(chunk);
    });
  }

  // The node at `depth` whose region holds the point: down the splits chosen so far.
  std::size_t route(const double p[3], std::uint32_t id, std::size_t depth) const {
    std::size_t i = 0;
    for (std::size_t d = 0; d < depth; ++d) {
      const Split& s = splits_[i];
      i = Key{p[s.axis], id} < s.median ? 2 * i + 1 : 2 * i + 2;
    }
    return i;
  }

  static std::vector<Segment> children(const std::vector<Segment>& level) {
    std::vector<Segment> next;
    for (const Segment& s : level) {
      const std::uint32_t mid = detail::split_position(s.begin, s.end);
      next.push_back({2 * s.node + 1, s.begin, mid, {}, {}});
      next.push_back({2 * s.node + 2, mid, s.end, {}, {}});
    }
    return next;
  }

  // The boxes of a level's nodes, from their points; each must hold its range's count of them.
  void measure_boxes(std::vector<Segment>& level, std::size_t depth) const {
    struct Box {
      double lo[3], hi[3];
      std::uint64_t count;
    };
    constexpr double inf = std::numeric_limits<double>::infinity();
    const Box empty{{inf, inf, inf}, {-inf, -inf, -inf}, 0};
    tbb::enumerable_thread_specific<std::vector<Box>> local(level.size(), empty);
    const std::size_t first = (std::size_t{1} << depth) - 1;
    for_each_chunk([&](const SpillChunk& chunk) {
      std::vector<Box>& boxes = local.local();
      double p[3];
      for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
        chunk.point(i, p);
        Box& b = boxes[route(p, static_cast<std::uint32_t>(i), depth) - first];
        for (int a = 0; a < 3; ++a) {
          b.lo[a] = std::min(b.lo[a], p[a]);
          b.hi[a] = std::max(b.hi[a], p[a]);
        }
        ++b.count;
      }
    });
    for (std::size_t k = 0; k < level.size(); ++k) {
      Box all = empty;
      for (const std::vector<Box>& boxes : local) {
        for (int a = 0; a < 3; ++a) {
          all.lo[a] = std::min(all.lo[a], boxes[k].lo[a]);
          all.hi[a] = std::max(all.hi[a], boxes[k].hi[a]);
        }
        all.count += boxes[k].count;
      }
      if (all.count != level[k].end - level[k].begin)
        throw std::logic_error("out-of-core split: a median's rank is off");
      std::copy(all.lo, all.lo + 3, level[k].lo);
      std::copy(all.hi, all.hi + 3, level[k].hi);
    }
  }

  void select_medians(const std::vector<Segment>& level, std::size_t depth) {
    const std::size_t bins = std::max(kLeastBins, kAllBins / level.size()), group = kAllBins / bins;
    for (std::size_t g = 0; g < level.size(); g += group)
      select_group(level, depth, g, std::min(level.size(), g + group), bins);
  }

  // The medians of the level's nodes [g0, g1): histogram passes narrow each node's key interval
  // (by coordinate, or by index where the coordinates in it are all equal) until it holds few
  // enough points to collect and select from in memory.
  void select_group(const std::vector<Segment>& level, std::size_t depth, std::size_t g0, std::size_t g1,
                    std::size_t bins) {
    const std::size_t first = (std::size_t{1} << depth) - 1, m = g1 - g0;
    const std::uint64_t limit = std::max<std::size_t>(2, collect_limit_ / m);
    std::vector<Selection> sel;
    for (std::size_t k = g0; k < g1; ++k) {
      const Segment& s = level[k];
      const int axis = detail::split_axis(s.lo, s.hi);
      sel.push_back({axis,
                     {s.lo[axis], 0},
                     {s.hi[axis], std::numeric_limits<std::uint32_t>::max()},
                     std::uint64_t{s.end} - s.begin,
                     std::uint64_t{detail::split_position(s.begin, s.end) - s.begin}});
    }
    // The selection of the point's node where it is in this group and in its interval.
    auto find = [&](const SpillChunk& chunk, std::size_t i, Key& key) -> Selection* {
      double p[3];
      chunk.point(i, p);
      const std::size_t k = route(p, static_cast<std::uint32_t>(i), depth) - first;
      if (k < g0 || k >= g1) return nullptr;
      Selection& s = sel[k - g0];
      key = Key{p[s.axis], static_cast<std::uint32_t>(i)};
      return s.lo <= key && key <= s.hi ? &s : nullptr;
    };
    auto unresolved = [&] {
      return std::any_of(sel.begin(), sel.end(), [&](const Selection& s) { return s.count > limit; });
    };
    while (unresolved()) {
      ++stats_.selection_passes;
      tbb::enumerable_thread_specific<Histogram> local([&] { return Histogram(m * bins); });
      for_each_chunk([&](const SpillChunk& chunk) {
        Histogram& h = local.local();
        for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
          Key k;
          Selection* s = find(chunk, i, k);
          if (!s || s->count <= limit) continue;
          const bool by_id = s->lo.c == s->hi.c;
          const double f = by_id ? (k.id - double(s->lo.id)) / (double(s->hi.id) - s->lo.id + 1.0)
                                 : (k.c - s->lo.c) / (s->hi.c - s->lo.c);
          h.add(static_cast<std::size_t>(s - sel.data()) * bins +
                    std::min(bins - 1, static_cast<std::size_t>(std::max(0.0, f) * double(bins))),
                k);
        }
      });
      const Histogram all = Histogram::merged(local, m * bins);
      for (std::size_t j = 0; j < m; ++j) {
        Selection& s = sel[j];
        if (s.count <= limit) continue;
        std::size_t b = j * bins;
        while (s.rank >= all.count[b]) s.rank -= all.count[b++];
        s.lo = all.lo[b];
        s.hi = all.hi[b];
        s.count = all.count[b];
      }
    }
    ++stats_.selection_passes;
    tbb::enumerable_thread_specific<std::vector<std::vector<Key>>> local(m);
    for_each_chunk([&](const SpillChunk& chunk) {
      std::vector<std::vector<Key>>& keys = local.local();
      for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
        Key k;
        if (Selection* s = find(chunk, i, k)) keys[static_cast<std::size_t>(s - sel.data())].push_back(k);
      }
    });
    for (std::size_t j = 0; j < m; ++j) {
      std::vector<Key> keys;  // unique keys: the one of rank r whatever the threads' order
      keys.reserve(sel[j].count);
      for (std::vector<std::vector<Key>>& part : local) {
        keys.insert(keys.end(), part[j].begin(), part[j].end());
        std::vector<Key>().swap(part[j]);
      }
      auto nth = keys.begin() + static_cast<std::ptrdiff_t>(sel[j].rank);
      std::nth_element(keys.begin(), nth, keys.end());
      const Segment& s = level[g0 + j];
      splits_[s.node] = {sel[j].axis, *nth};
      ix_.nodes_[s.node].begin = s.begin;
      ix_.nodes_[s.node].end = s.end;
    }
  }

  // Every point into its subtree's range of the index's columns, in input order within it: one
  // pass counts each block's points of each subtree, the next writes each block's at its offsets,
  // a chunk at a time, each subtree's run of the chunk by one write a column.
  void scatter(const std::vector<Segment>& level, std::size_t depth) {
    const std::size_t first = (std::size_t{1} << depth) - 1, n = spill_.size(), m = level.size();
    const std::size_t chunks = (n + kChunkPoints - 1) / kChunkPoints;
    const std::size_t block = kChunkPoints * ((chunks * m + scatter_counts_ - 1) / scatter_counts_);
    const std::size_t blocks = (n + block - 1) / block;
    tbb::enumerable_thread_specific<SpillChunk> chunks_read;
    // Calls f(block, chunk) for every chunk of every block, the blocks in parallel.
    auto each_block = [&](auto&& f) {
      tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
        SpillChunk& chunk = chunks_read.local();
        for (std::size_t at = b * block, end = std::min(n, at + block); at < end; at += kChunkPoints) {
          chunk.read(spill_, at, std::min(end, at + kChunkPoints));
          f(b, chunk);
        }
      });
    };
    std::vector<std::uint32_t> offsets(blocks * m);
    each_block([&](std::size_t b, const SpillChunk& chunk) {
      double p[3];
      for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
        chunk.point(i, p);
        ++offsets[b * m + route(p, static_cast<std::uint32_t>(i), depth) - first];
      }
    });
    for (std::size_t k = 0; k < m; ++k) {
      std::uint32_t at = level[k].begin;
      for (std::size_t b = 0; b < blocks; ++b) at += std::exchange(offsets[b * m + k], at);
      if (at != level[k].end) throw std::logic_error("out-of-core split: a median's rank is off");
    }
    tbb::enumerable_thread_specific<ScatterChunk> local(m);
    each_block([&](std::size_t b, const SpillChunk& chunk) {
      ScatterChunk& c = local.local();
      c.gather(*this, chunk, depth);
      c.write(columns_, std::span(offsets).subspan(b * m, m));
    });
  }

  // A chunk's points grouped by subtree (in input order within each), for the scatter.
  struct ScatterChunk {
    std::vector<std::uint32_t> start, id, node, next;  // node: each point's subtree; next: its slot
    std::vector<double> xyz[3];
    explicit ScatterChunk(std::size_t subtrees) : start(subtrees + 1) {}

    void gather(const OutOfCoreIndexBuilder& b, const SpillChunk& chunk, std::size_t depth) {
      const std::size_t first = (std::size_t{1} << depth) - 1, begin = chunk.begin, n = chunk.end - begin;
      node.resize(n);
      std::fill(start.begin(), start.end(), 0);
      double p[3];
      for (std::size_t i = 0; i < n; ++i) {
        chunk.point(begin + i, p);
        node[i] =
            static_cast<std::uint32_t>(b.route(p, static_cast<std::uint32_t>(begin + i), depth) - first);
        ++start[node[i] + 1];
      }
      for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
      id.resize(n);
      for (auto& c : xyz) c.resize(n);
      next.assign(start.begin(), start.end() - 1);
      for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t to = next[node[i]]++;
        chunk.point(begin + i, p);
        for (int a = 0; a < 3; ++a) xyz[a][to] = p[a];
        id[to] = static_cast<std::uint32_t>(begin + i);
      }
    }

    // Each subtree's run at its next offset in the columns (order, x, y, z), the offsets advanced.
    void write(const MappedBuffer* const columns[4], std::span<std::uint32_t> offsets) const {
      for (std::size_t k = 0; k + 1 < start.size(); ++k) {
        const std::uint32_t from = start[k], count = start[k + 1] - from;
        if (count == 0) continue;
        const std::uint64_t at = offsets[k];
        columns[0]->file().write_at(at * sizeof(std::uint32_t), id.data() + from,
                                    count * sizeof(std::uint32_t));
        for (int a = 0; a < 3; ++a)
          columns[1 + a]->file().write_at(at * sizeof(double), xyz[a].data() + from, count * sizeof(double));
        offsets[k] += count;
      }
    }
  };

  // A subtree below the streamed levels, read from its range of the columns and built there as
  // in memory.
  void build_subtree(const Segment& s) {
    ++stats_.subtrees;
    const std::size_t n = s.end - s.begin;
    std::vector<double> xyz[3];
    std::vector<std::uint32_t> id(n), perm(n);
    columns_[0]->file().read_at(std::uint64_t{s.begin} * sizeof(std::uint32_t), id.data(),
                                n * sizeof(std::uint32_t));
    for (int a = 0; a < 3; ++a) {
      xyz[a].resize(n);
      columns_[1 + a]->file().read_at(std::uint64_t{s.begin} * sizeof(double), xyz[a].data(),
                                      n * sizeof(double));
    }
    std::iota(perm.begin(), perm.end(), 0u);
    detail::split_subtree({{xyz[0].data(), xyz[1].data(), xyz[2].data()}, id.data()}, perm, s.node, s.begin,
                          ix_.first_leaf_, ix_.nodes_);
    for (std::size_t j = 0; j < n; ++j) {
      ix_.x_[s.begin + j] = xyz[0][perm[j]];
      ix_.y_[s.begin + j] = xyz[1][perm[j]];
      ix_.z_[s.begin + j] = xyz[2][perm[j]];
      ix_.order_[s.begin + j] = id[perm[j]];
    }
    detail::summarize_subtree(ix_.nodes_, s.node, ix_.first_leaf_, ix_.points(), ix_.origin_);
    ix_.release_pages();
  }

  const PointSpill& spill_;
  std::size_t subtree_points_, collect_limit_, scatter_counts_;
  std::function<void(std::size_t, std::size_t)> progress_;
  OutOfCoreBuildStats& stats_;
  std::size_t depth_ = 0;
  std::vector<Split> splits_;            // of the streamed levels' nodes
  const MappedBuffer* columns_[4] = {};  // the index's order, x, y and z
  SpatialIndex ix_;
};

PointSpill::PointSpill(std::string temp_dir)
    : dir_(std::move(temp_dir)), col_files_{TempFile(dir_, 0), TempFile(dir_, 0), TempFile(dir_, 0)} {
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
  }
  col_writers_[0]->append(chunk.x.data(), chunk.size() * sizeof(double));
  col_writers_[1]->append(chunk.y.data(), chunk.size() * sizeof(double));
  col_writers_[2]->append(chunk.z.data(), chunk.size() * sizeof(double));
  n_ += chunk.size();
}

void PointSpill::finish() {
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

void PointSpill::read(std::size_t begin, std::size_t end, double* x, double* y, double* z) const {
  double* to[3] = {x, y, z};
  for (int a = 0; a < 3; ++a)
    columns_[a].file().read_at(begin * sizeof(double), to[a], (end - begin) * sizeof(double));
}

std::size_t index_table_bytes(std::size_t points, std::size_t leaf_size) {
  const std::size_t depth =
      detail::tree_depth(std::max<std::size_t>(1, points), std::max<std::size_t>(1, leaf_size));
  const std::size_t nodes = (std::size_t{2} << depth) - 1, leaves = std::size_t{1} << depth;
  return nodes * (sizeof(IndexNode) + sizeof(kernels::NodeRecord)) + leaves * sizeof(kernels::SingleLeaf);
}

SpatialIndex build_out_of_core_index(const PointSpill& spill, const OutOfCoreBuild& how,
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
