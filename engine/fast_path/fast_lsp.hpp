// The certified fast path of PointLSP and DP (spec §7): pass 1 from the exact near field plus
// interval bounds on the far field (engine/fast_path/pass_one.hpp), later passes as prefixes of the sorted
// pass-2 ball (engine/fast_path/s2_ball.hpp), blocks of queries sharing one walk
// (engine/fast_path/block_plan.hpp).
#pragma once

#include "engine/fast_path/block_plan.hpp"
#include "engine/fast_path/fast_scratch.hpp"
#include "engine/fast_path/pass_one.hpp"
#include "engine/fast_path/s2_ball.hpp"
#include "engine/fast_path/single_leaves.hpp"
#include "engine/index.hpp"
#include "engine/lsp.hpp"

namespace lsproj {

// Projects q onto the indexed cloud (LSP, or DP along the unit vector *direction). Pass 1 is first
// bounded (exact near field, interval far field); where that decides nothing it is evaluated
// exactly through the index. Returns false when a decision lies within rounding of its threshold
// even then, or when S2's ball holds over a quarter of the cloud: the caller runs the direct
// evaluation. On true, `out` equals the direct
// evaluation's result up to floating-point re-association.
// With a plan (built for a box holding q) pass 1 starts from it instead of walking from the root.
bool project_fast(const SpatialIndex& index, const Vec3& q, const Vec3* direction, const EngineParams& params,
                  FastScratch& scratch, Projection& out, FastCounters& counters,
                  const BlockPlan* plan = nullptr);

}  // namespace lsproj
