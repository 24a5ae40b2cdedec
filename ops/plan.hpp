// A thinning or projection job split into parts that run independently (on the nodes of a
// cluster) and a merge that writes what one process would have: `lsproj plan`, `lsproj thin --plan
// DIR --part I` (or `project`), `lsproj merge`. The plan directory holds the shared part of the job,
// built once: the input's coordinates, the out-of-core index (engine/out_of_core/out_of_core_index.hpp), the
// resolved parameters (so every part uses the same h and support), a projection's queries sorted by
// subtree, and a manifest naming the parts: contiguous runs of the index's top-level subtrees,
// balanced by their queries' estimated work. A part writes its results into the directory
// atomically, so a rerun replaces them; the merge checks every part is there and from this plan.
#pragma once

#include "engine/out_of_core/input_order.hpp"
#include "engine/out_of_core/out_of_core_index.hpp"
#include "engine/scheduler.hpp"
#include "ops/project_out_of_core.hpp"

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace lsproj {

struct PlanPart {
  std::size_t part = 0;
  std::vector<SubtreeRange> subtrees;      // in column order
  std::vector<std::uint64_t> query_first;  // subtrees.size() + 1: the queries of subtree s are
                                           // [query_first[s], query_first[s + 1]) of the plan's
                                           // query order (thinning: the subtree's own points)
  std::size_t points = 0;                  // its queries
  double cost = 0.0;                       // estimated work (see docs/cluster.md)
  // The part's range of the index's order: its subtrees are consecutive.
  std::uint32_t begin() const { return subtrees.front().begin; }
  std::uint32_t end() const { return subtrees.back().end; }
  std::uint64_t query_begin() const { return query_first.front(); }
  std::uint64_t query_end() const { return query_first.back(); }
  QueryBlocks blocks() const { return {subtrees, query_first}; }
};

struct Plan {
  std::string dir, id, input;  // id: names this plan in every part's result
  std::uint64_t input_bytes = 0;
  std::optional<std::size_t> scan;  // the E57 scan read (JobOptions::scan), for the parts and the merge
  std::size_t points = 0;
  EngineParams params;
  std::vector<PlanPart> parts;
  // A projection job (lsproj plan --queries): its queries, sorted by subtree into the plan, and
  // the direction of DP (none: PointLSP). Empty queries_input: a thinning job.
  std::string queries_input;
  std::size_t queries = 0;
  std::optional<Vec3> direction;
  bool projects() const { return !queries_input.empty(); }
  // Bytes of one result in a part's file: a moved point, or a projection record.
  std::size_t result_bytes() const;
};

// Thinning's queries as blocks: each top-level subtree's own points.
QueryBlocks point_blocks(const SpatialIndex& index, std::size_t subtree_points);

// Splits the blocks' subtrees into `parts` contiguous runs of about equal estimated work: each
// subtree's work is measured on a strided sample of at most 256 of its queries (query_at(k): the
// k-th query in block order) projected through the fast path (points weighed and nodes bounded per
// query), scaled to its query count. `release` drops the caller's mapped pages between samples.
std::vector<PlanPart> balance_parts(const CloudView& cloud, const SpatialIndex& index,
                                    const QueryBlocks& blocks,
                                    const std::function<Vec3(std::uint64_t)>& query_at,
                                    const EngineParams& params, const std::optional<Vec3>& direction,
                                    const RunOptions& options, std::size_t parts,
                                    const std::function<void()>& release);

// Writes the plan into plan.dir (the input's columns, the index, a projection's sorted queries,
// then the manifest, which marks the plan complete); throws OutputError.
void write_plan(const Plan& plan, const PointSpill& spill, const SpatialIndex& index,
                const SortedQueries* queries = nullptr);
// Reads dir's manifest; throws InputError where there is no complete plan.
Plan read_plan(const std::string& dir);

// The result files of part `part`.
std::string part_results_path(const Plan& plan, std::size_t part);
std::string part_report_path(const Plan& plan, std::size_t part);

// Runs part `part` of the plan: projects its queries onto the whole cloud, then writes its results
// (thinning: x, y, z doubles in the index's order; projection: ProjectionRecords in the plan's query
// order) and its report (JSON: plan id, part, points, seconds) atomically into the plan directory.
// Returns the projections' counts.
RunStats run_part(const Plan& plan, std::size_t part, const RunOptions& options, FastCounters* counters,
                  FarReads* far, double* seconds = nullptr);

// Throws InputError naming every part that is missing, incomplete or from another plan.
void check_parts(const Plan& plan);
// A thinning plan's moved points as one column in the index's order (x, y, z per point), in a
// mapped temporary file under the plan directory (check_parts first).
MappedBuffer gather_parts(const Plan& plan);
// A projection plan's results put into `results` (plan.queries records) by query index.
void gather_projections(const Plan& plan, InputOrder& results);

}  // namespace lsproj
