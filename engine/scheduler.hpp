// The task-parallel scheduler: projects many queries onto one cloud in fixed-size blocks on a TBB
// arena, one reusable scratch per thread. Results depend on neither thread count nor block size.
#pragma once

#include <lsproj/cloud.hpp>
#include "engine/fast_path/fast_lsp.hpp"
#include "engine/index.hpp"
#include "engine/lsp.hpp"
#include "engine/params.hpp"

#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

namespace lsproj {

// The threads a run uses: options.threads, or every hardware thread where it is 0.
int thread_count(const RunOptions& options);

// Builds the spatial index of a cloud on options.threads threads.
SpatialIndex build_index(const CloudView& cloud, const RunOptions& options);

// Projects every query (LSP, or DP along *direction) onto the cloud; results in query order.
// `index` is the cloud's (built here when null). Unless options.exact, queries take the certified
// fast path over it, falling back to the direct evaluation per query; the direct evaluation runs on
// the index's points, whose order the fast path's sets keep. `counters` (if given) receives the
// fast path's statistics.
// Queries are processed in spatial (Morton) order; the results do not depend on it.
std::vector<Projection> project_queries(const CloudView& cloud, const CloudView& queries,
                                        const EngineParams& params, const std::optional<Vec3>& direction,
                                        const RunOptions& options, const SpatialIndex* index = nullptr,
                                        FastCounters* counters = nullptr);

// The same, handing each result to take(query index, result) instead of keeping them: called from
// the worker threads, concurrently for distinct indices, once per query.
void project_each(const CloudView& cloud, const CloudView& queries, const EngineParams& params,
                  const std::optional<Vec3>& direction, const RunOptions& options, const SpatialIndex* index,
                  FastCounters* counters, const std::function<void(std::size_t, const Projection&)>& take);

// Runs body(begin, end) over [0, n) cut into blocks of options.block_size, on options.threads
// threads; the scheduler of every per-point operation whose results do not depend on the order.
void for_each_block(std::size_t n, const RunOptions& options,
                    const std::function<void(std::size_t, std::size_t)>& body);

// Query indices sorted along a Z-order (Morton) curve over the queries' bounding box (in parallel,
// in the calling task arena; the order is unique: ties go by index).
std::vector<std::uint32_t> spatial_order(const CloudView& queries);

}  // namespace lsproj
