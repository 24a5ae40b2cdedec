// A thinning job split into parts that run independently (on the nodes of a cluster) and a merge
// that writes what one process would have: `lsproj plan`, `lsproj thin --plan DIR --part I`,
// `lsproj merge`. The plan directory holds the shared part of the job, built once: the input's
// coordinates, the out-of-core index (engine/out_of_core_index.hpp), the resolved parameters (so
// every part uses the same h and support), and a manifest naming the parts: contiguous runs of the
// index's top-level subtrees, balanced by their estimated work. A part writes its moved points into
// the directory atomically, so a rerun replaces them; the merge checks every part is there and
// from this plan.
#pragma once

#include "engine/out_of_core_index.hpp"
#include "engine/scheduler.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace lsproj {

struct PlanPart {
  std::size_t part = 0;
  std::vector<SubtreeRange> subtrees;  // in column order
  std::size_t points = 0;
  double cost = 0.0;  // estimated work (see docs/cluster.md)
  // The part's range of the index's order: its subtrees are consecutive.
  std::uint32_t begin() const { return subtrees.front().begin; }
  std::uint32_t end() const { return subtrees.back().end; }
};

struct Plan {
  std::string dir, id, input;  // id: names this plan in every part's result
  std::uint64_t input_bytes = 0;
  std::size_t points = 0;
  ResolvedParams params;
  std::vector<PlanPart> parts;
};

// Splits the index's top-level subtrees (of at most subtree_points points) into `parts` contiguous
// runs of about equal estimated work: each subtree's work is measured on a strided sample of its
// points projected through the fast path (points weighed and nodes bounded per query).
std::vector<PlanPart> balance_parts(const PointSpill& spill, const SpatialIndex& index,
                                    const ResolvedParams& params, const RunOptions& options,
                                    std::size_t subtree_points, std::size_t parts);

// Writes the plan into plan.dir (the input's columns, the index, then the manifest, which marks the
// plan complete); throws OutputError.
void write_plan(const Plan& plan, const PointSpill& spill, const SpatialIndex& index);
// Reads dir's manifest; throws InputError where there is no complete plan.
Plan read_plan(const std::string& dir);

// The result files of part `part`.
std::string part_points_path(const Plan& plan, std::size_t part);
std::string part_report_path(const Plan& plan, std::size_t part);

// Runs part `part` of the plan: projects its subtrees onto the whole cloud, then writes its moved
// points (x, y, z doubles in the index's order) and its report (JSON: plan id, part, points,
// seconds) atomically into the plan directory. Returns the projections' counts.
RunStats run_part(const Plan& plan, std::size_t part, const RunOptions& options, FastCounters* counters,
                  double* seconds = nullptr);

// The parts' moved points as one column in the index's order (x, y, z per point), in a mapped
// temporary file under the plan directory; throws InputError naming every part that is missing,
// incomplete or from another plan.
MappedBuffer gather_parts(const Plan& plan);

}  // namespace lsproj
