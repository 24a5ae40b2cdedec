// The certified fast path of PointLSP and DP (spec §7): pass 1 from the exact near field plus
// interval bounds on the far field, later passes as prefixes of the sorted pass-2 ball.
#pragma once

#include "engine/index.hpp"
#include "engine/lsp.hpp"

#include <cstdint>
#include <vector>

namespace lsproj {

// What the fast path decided from bounds, and where it could not.
struct FastCounters {
  std::size_t queries = 0;
  std::size_t certified_decisions = 0;  // pass-1 decisions proved by the bounds (eps at K = 1, S2, eps at K = 2)
  std::size_t tightened = 0;            // queries that needed a second, tighter far-field traversal
  std::size_t fallbacks = 0;            // queries handed to the direct evaluation, of which:
  std::size_t fallback_pass_one = 0;    //   pass 1 is the returned pass (K = 1 stop, or max_iters = 1)
  std::size_t fallback_uncertain = 0;   //   a decision stayed uncertain after tightening
  void add(const FastCounters& o) {
    queries += o.queries;
    certified_decisions += o.certified_decisions;
    tightened += o.tightened;
    fallbacks += o.fallbacks;
    fallback_pass_one += o.fallback_pass_one;
    fallback_uncertain += o.fallback_uncertain;
  }
};

// Reusable per-thread buffers (no allocation once they are large enough).
struct FastScratch {
  struct Candidate {
    double alpha, dx, dy, dz;  // weight and p_i - q
    std::uint32_t index;       // original index, the tie-break of the sort
  };
  std::vector<Candidate> ball;
  std::vector<double> alpha, c0, cx, cy, cz;  // leaf weights; prefix sums over the sorted ball
  std::vector<std::uint32_t> stack;
};

// Projects q onto the indexed cloud (LSP, or DP along the unit vector *direction). Returns false
// when a decision could not be certified or pass 1 is the returned pass (K = 1 convergence or
// min-support, max_iters = 1): the caller then runs the direct evaluation. On true, `out` equals the
// direct evaluation's result up to floating-point re-association.
bool project_fast(const SpatialIndex& index, const Vec3& q, const Vec3* direction, const ResolvedParams& params,
                  FastScratch& scratch, Projection& out, FastCounters& counters);

}  // namespace lsproj
