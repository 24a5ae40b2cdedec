// Projecting queries onto a cloud larger than memory (lsproj project over the memory budget): the
// queries spilled as they stream in, sorted by the top-level subtree of the out-of-core index they
// lie in, so that a subtree's pages are read for all its queries together, projected a piece at a
// time (ops/thin_out_of_core.hpp), and their results handed back in query order
// (engine/out_of_core/input_order.hpp). Each query's projection is the in-memory one, so the output is too.
#pragma once

#include "engine/out_of_core/input_order.hpp"
#include "engine/out_of_core/out_of_core_index.hpp"
#include "ops/thin_out_of_core.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace lsproj {

// A query as spilled and sorted: its coordinates and input index.
struct QueryRecord {
  double p[3];
  std::uint32_t id, pad;
};
static_assert(sizeof(QueryRecord) == 32);

// The queries as they stream in, in input order, in a temporary file.
class QuerySpill {
 public:
  explicit QuerySpill(const std::string& temp_dir);
  void add(const CloudView& chunk);  // throws std::invalid_argument past 2^32 - 1 queries
  void finish();
  std::size_t size() const { return n_; }
  const TempFile& file() const { return file_; }

 private:
  TempFile file_;
  std::unique_ptr<TempWriter> writer_;
  std::size_t n_ = 0;
};

// Queries grouped by the subtree they lie in: those of subtrees[s] are [first[s], first[s + 1]) of
// the sorted records.
struct QueryBlocks {
  std::vector<SubtreeRange> subtrees;
  std::vector<std::uint64_t> first;  // subtrees.size() + 1 entries
  // The range of the index's order spanned by the subtrees of sorted queries [q, q + n), n > 0.
  std::pair<std::uint32_t, std::uint32_t> own_range(std::size_t q, std::size_t n) const;
};

// The spilled queries sorted by the top-level subtree (of at most subtree_points points) whose
// region they fall in, by descending the index towards the nearer child, then by input index.
struct SortedQueries {
  QueryBlocks blocks;
  MappedBuffer records;  // QueryRecord per query, sorted
  std::span<const QueryRecord> view() const {
    return records.as<const QueryRecord>(blocks.first.empty() ? 0 : blocks.first.back());
  }
};
SortedQueries sort_by_subtree(const QuerySpill& spill, const SpatialIndex& index, std::size_t subtree_points,
                              const std::string& temp_dir);

// One row of project's output, as results are stored and put back into query order.
struct ProjectionRecord {
  double point[3], direction[3], t;
  std::uint64_t support;
  std::uint32_t iterations;
  std::uint8_t stop, surface, pad[2];
};
static_assert(sizeof(ProjectionRecord) == 72);
ProjectionRecord to_record(const Projection& r);
Projection from_record(const ProjectionRecord& r);
// A projection put back into input order: its slot, the bucket file's entry read, the piece's
// results (the same again) and its sorted query.
inline constexpr std::size_t kEmitProjectionBytes = 3 * sizeof(ProjectionRecord) + sizeof(QueryRecord);

// Projects the sorted queries [begin, end) (`blocks` must cover them) onto the cloud, in pieces of
// at most `piece`, calling put(input index, result) for each in sorted order on the calling thread.
RunStats project_sorted(const CloudView& cloud, const SpatialIndex& index,
                        std::span<const QueryRecord> sorted, const QueryBlocks& blocks, std::size_t begin,
                        std::size_t end, std::size_t piece, const EngineParams& params,
                        const std::optional<Vec3>& direction, const RunOptions& options,
                        FastCounters* counters, FarReads* far, const std::function<void()>& release,
                        const std::function<void(std::uint32_t, const ProjectionRecord&)>& put);

}  // namespace lsproj
