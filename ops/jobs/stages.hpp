// The stages the file jobs share, between reading and writing: a cloud read within the memory
// budget (spilled to temporary files past it), the index and the parameters resolved against it (in
// memory, or out of core from a spill), and the outputs written in input order.
#pragma once

#include "engine/index.hpp"
#include "engine/out_of_core/input_order.hpp"
#include "engine/out_of_core/out_of_core_index.hpp"
#include "io/format.hpp"
#include "ops/thin_out_of_core.hpp"

#include <lsproj/cloud.hpp>
#include <lsproj/params.hpp>
#include <lsproj/projection.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lsproj {

class JobContext;
class StageTimer;

// UsageError naming what is wrong with parameters a caller passed (validate).
void require_valid(const Params& params);

// "1.50 GiB"
std::string gigabytes(std::size_t bytes);
// Bytes of attributes a point of the cloud holds (its schema's columns).
std::size_t attribute_bytes_of(const Cloud& cloud);

// The cloud's index (built for exact runs too: the defaults' estimates read it, and the direct
// evaluation runs on its points) and the parameters resolved against the cloud.
struct Prepared {
  std::optional<SpatialIndex> index;
  EngineParams params;
  std::size_t estimated_bytes = 0;  // the job's estimated peak (engine/memory.hpp)
  const SpatialIndex* index_or_null() const { return index ? &*index : nullptr; }
};
// `queries`: separate query points (project), counted in the memory estimate. UsageError where the
// in-memory job does not fit the budget, naming the smallest that works.
Prepared prepare(const Cloud& cloud, const Params& params, const JobContext& job, StageTimer& timer,
                 std::size_t queries = 0);

// A file's points as read: in memory while fits(points, attribute bytes per point) holds (and the job
// may go out of core), else spilled to temporary files under temp_dir from the chunk that crossed it
// on. InputError where the file holds no points.
struct ReadInput {
  io::LoadedCloud loaded;             // the points (none once spilled); the schema and layout always
  std::unique_ptr<PointSpill> spill;  // finished where set
  std::size_t size() const { return spill ? spill->size() : loaded.cloud.size(); }
  // Moves the points in memory into a new spill (not finished).
  void spill_loaded(const std::string& temp_dir);
};
ReadInput read_within_budget(const std::string& input, const JobContext& job, const std::string& temp_dir,
                             const std::function<bool(std::size_t, std::size_t)>& fits);

// The spilled cloud's index built out of core (subtrees of at most subtree_points points) and the
// parameters resolved against it, every mapped page dropped afterwards.
struct SpilledIndex {
  SpatialIndex index;
  EngineParams params;
  OutOfCoreBuildStats build;
};
SpilledIndex index_spill(PointSpill& spill, std::size_t subtree_points, const Params& params,
                         const JobContext& job, StageTimer& timer);

// The out-of-core plan of a job over `points` points within the budget (ops/thin_out_of_core.hpp);
// UsageError naming the smallest budget that works where there is none. emit_point_bytes: what a
// result put back into input order costs.
OutOfCorePlan out_of_core_plan(std::size_t points, const JobContext& job,
                               std::size_t emit_point_bytes = kEmitPointBytes);

// What one pass over a file learns without keeping its points: its schema, point count, bounds and
// layout (complete only at the end: a LAS file's EVLRs follow its points).
struct FileSummary {
  Cloud schema;
  std::uint64_t points = 0;
  Bounds bounds;
  io::Layout layout;
};
FileSummary summarize_file(const std::string& path, const JobContext& job);

// A whole file that must hold points (InputError otherwise).
io::LoadedCloud load_nonempty(const std::string& path, const JobContext& job);

// thin's output from moved points in input order: the input read again chunk by chunk, each point
// replaced, through the sink (committed at the end); InputError where the input changed.
void write_thinned(const std::string& input, io::ChunkSink& sink, std::size_t n, MovedInInputOrder& moved,
                   const JobContext& job);

// project's output rows: p*, nx ny nz, t, iterations, support, stop (projection_cloud({}): the schema).
Cloud projection_cloud(const std::vector<Projection>& results);
// project's output from its results in query order (records of ops/project_out_of_core.hpp), a chunk
// at a time through the sink (committed at the end).
void write_projections(io::ChunkSink& sink, InputOrder& results, const JobContext& job);

}  // namespace lsproj
