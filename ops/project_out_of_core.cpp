#include "ops/project_out_of_core.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace lsproj {

namespace {

constexpr std::size_t kChunkRecords = std::size_t{1} << 16;

// The subtree a point falls in: from the root towards the child whose box is nearer (the left one on
// a tie, the non-empty one where a child is empty) until a subtree's node.
std::size_t locate(const SpatialIndex& index, const std::vector<std::int64_t>& subtree_of,
                   const double q[3]) {
  const auto& nodes = index.nodes();
  std::size_t i = 0;
  while (i >= subtree_of.size() || subtree_of[i] < 0) {
    const std::size_t l = 2 * i + 1, r = 2 * i + 2;
    const bool l_empty = nodes[l].begin == nodes[l].end, r_empty = nodes[r].begin == nodes[r].end;
    i = r_empty ||
                (!l_empty && box_min_squared_distance(nodes[l], q) <= box_min_squared_distance(nodes[r], q))
            ? l
            : r;
  }
  return static_cast<std::size_t>(subtree_of[i]);
}

// Calls f(record) for every spilled query, in input order.
template <class F>
void for_each_query(const QuerySpill& spill, F&& f) {
  std::vector<QueryRecord> buf(kChunkRecords);
  for (std::size_t at = 0; at < spill.size(); at += kChunkRecords) {
    const std::size_t n = std::min(kChunkRecords, spill.size() - at);
    spill.file().read_at(std::uint64_t{at} * sizeof(QueryRecord), buf.data(), n * sizeof(QueryRecord));
    for (std::size_t k = 0; k < n; ++k) f(buf[k]);
  }
}

}  // namespace

QuerySpill::QuerySpill(const std::string& temp_dir) : file_(temp_dir, 0) {
  writer_ = std::make_unique<TempWriter>(file_, 0);
}

void QuerySpill::add(const CloudView& chunk) {
  if (chunk.size() > std::numeric_limits<std::uint32_t>::max() - n_)
    throw std::invalid_argument("a job projects at most 2^32 - 1 queries");
  for (std::size_t k = 0; k < chunk.size(); ++k) {
    const QueryRecord r{{chunk.x[k], chunk.y[k], chunk.z[k]}, static_cast<std::uint32_t>(n_ + k), 0};
    writer_->append(&r, sizeof r);
  }
  n_ += chunk.size();
}

void QuerySpill::finish() {
  writer_->flush();
}

std::pair<std::uint32_t, std::uint32_t> QueryBlocks::own_range(std::size_t q, std::size_t n) const {
  const auto block = [&](std::uint64_t k) {
    return static_cast<std::size_t>(std::upper_bound(first.begin(), first.end(), k) - first.begin()) - 1;
  };
  return {subtrees[block(q)].begin, subtrees[block(q + n - 1)].end};
}

SortedQueries sort_by_subtree(const QuerySpill& spill, const SpatialIndex& index, std::size_t subtree_points,
                              const std::string& temp_dir) {
  SortedQueries out;
  QueryBlocks& b = out.blocks;
  b.subtrees = top_subtrees(index, subtree_points);
  std::size_t top = 0;
  for (const SubtreeRange& s : b.subtrees) top = std::max(top, s.node + 1);
  std::vector<std::int64_t> subtree_of(top, -1);
  for (std::size_t s = 0; s < b.subtrees.size(); ++s)
    subtree_of[b.subtrees[s].node] = static_cast<std::int64_t>(s);
  // Two passes over the spill: the queries per subtree, then each written into its subtree's region.
  std::vector<std::uint64_t> count(b.subtrees.size(), 0);
  for_each_query(spill, [&](const QueryRecord& r) { ++count[locate(index, subtree_of, r.p)]; });
  b.first.assign(b.subtrees.size() + 1, 0);
  for (std::size_t s = 0; s < count.size(); ++s) b.first[s + 1] = b.first[s] + count[s];
  TempFile sorted(temp_dir, std::uint64_t{spill.size()} * sizeof(QueryRecord));
  // Writers' buffers within 64 MiB together, from 4 KiB to 1 MiB each.
  const std::size_t buffer = std::clamp<std::size_t>(
      (std::size_t{64} << 20) / std::max<std::size_t>(1, b.subtrees.size()), 4096, std::size_t{1} << 20);
  std::vector<std::unique_ptr<TempWriter>> writers;
  for (std::size_t s = 0; s < b.subtrees.size(); ++s)
    writers.push_back(std::make_unique<TempWriter>(sorted, b.first[s] * sizeof(QueryRecord), buffer));
  for_each_query(
      spill, [&](const QueryRecord& r) { writers[locate(index, subtree_of, r.p)]->append(&r, sizeof r); });
  for (auto& w : writers) w->flush();
  index.release_pages();
  out.records = MappedBuffer(std::move(sorted), std::uint64_t{spill.size()} * sizeof(QueryRecord));
  return out;
}

ProjectionRecord to_record(const Projection& r) {
  ProjectionRecord o{};
  for (int a = 0; a < 3; ++a) {
    o.point[a] = r.point[a];
    o.direction[a] = r.direction[a];
  }
  o.t = r.t;
  o.support = r.support;
  o.iterations = r.iterations;
  o.stop = static_cast<std::uint8_t>(r.stop);
  o.surface = static_cast<std::uint8_t>(r.surface);
  return o;
}

Projection from_record(const ProjectionRecord& r) {
  Projection o;
  o.point = Vec3(r.point[0], r.point[1], r.point[2]);
  o.direction = Vec3(r.direction[0], r.direction[1], r.direction[2]);
  o.t = r.t;
  o.support = r.support;
  o.iterations = r.iterations;
  o.stop = static_cast<StopReason>(r.stop);
  o.surface = static_cast<FittedSurface>(r.surface);
  return o;
}

RunStats project_sorted(const CloudView& cloud, const SpatialIndex& index,
                        std::span<const QueryRecord> sorted, const QueryBlocks& blocks, std::size_t begin,
                        std::size_t end, std::size_t piece, const EngineParams& params,
                        const std::optional<Vec3>& direction, const RunOptions& options,
                        FastCounters* counters, FarReads* far, const std::function<void()>& release,
                        const std::function<void(std::uint32_t, const ProjectionRecord&)>& put) {
  Cloud coords;
  std::vector<ProjectionRecord> results;  // the piece's, by position in it
  std::size_t piece_first = 0;
  QueryPieces pieces;
  pieces.count = end - begin;
  pieces.piece = piece;
  pieces.queries = [&](std::size_t first, std::size_t n) {
    piece_first = first;
    coords.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      const QueryRecord& r = sorted[begin + first + k];
      coords.x[k] = r.p[0];
      coords.y[k] = r.p[1];
      coords.z[k] = r.p[2];
    }
    results.resize(n);
    return coords.view();
  };
  pieces.own_range = [&](std::size_t first, std::size_t n) { return blocks.own_range(begin + first, n); };
  pieces.release = release;
  return project_pieces(
      cloud, index, pieces, params, direction, options, counters, far,
      [&](std::size_t k, const Projection& r) { results[k - piece_first] = to_record(r); },
      [&](std::size_t first, std::size_t n) {
        for (std::size_t k = 0; k < n; ++k) put(sorted[begin + first + k].id, results[k]);
      });
}

}  // namespace lsproj
