// The certified fast path of PointLSP and DP (spec §7): pass 1 from the exact near field plus
// interval bounds on the far field, later passes as prefixes of the sorted pass-2 ball.
#pragma once

#include "engine/far_field.hpp"
#include "engine/index.hpp"
#include "engine/lsp.hpp"
#include "kernels/weights.hpp"

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace lsproj {

// What the fast path decided from bounds, and where it could not.
struct FastCounters {
  std::size_t queries = 0;
  std::size_t certified_decisions = 0;  // pass-1 decisions proved by the bounds (eps at K = 1, S2, eps at K = 2)
  std::size_t tightened = 0;            // queries whose pass 1 was evaluated exactly (opened completely, or returned)
  std::size_t fallbacks = 0;            // queries handed to the direct evaluation (a tie within rounding)
  std::size_t direct_by_cost = 0;       // queries whose S2 ball holds over a quarter of the cloud: direct is cheaper
  std::size_t leaves_weighed = 0;       // leaves weighed in pass 1 (those beyond the ball in single precision where they can be)
  std::size_t nodes_bounded = 0;        // far-field nodes bounded in pass 1
  std::size_t refinement_rounds = 0;
  std::size_t expansions = 0;           // queries that took a block's far field from its local expansion
  std::size_t heaviest = 0;             // queries whose S2 is the m heaviest points (min-support at pass 1, spec §4)
  std::size_t pass_one_returned = 0;    // of `tightened`, those returning pass 1 (eps at K = 1, max-iters 1, cloud below m)
  void add(const FastCounters& o) {
    pass_one_returned += o.pass_one_returned;
    heaviest += o.heaviest;
    expansions += o.expansions;
    leaves_weighed += o.leaves_weighed;
    nodes_bounded += o.nodes_bounded;
    refinement_rounds += o.refinement_rounds;
    queries += o.queries;
    certified_decisions += o.certified_decisions;
    tightened += o.tightened;
    fallbacks += o.fallbacks;
    direct_by_cost += o.direct_by_cost;
  }
};

// The partition of the index shared by a block of nearby queries: the nodes farthest from the
// block's box summed into one local expansion, the nodes well separated from it (for the scale h)
// bounded as wholes per query, and the leaves that are not, weighed.
struct BlockPlan {
  BlockExpansion expansion;
  std::vector<std::uint32_t> near_leaves, far_nodes;
  std::vector<kernels::SingleLeaf> near_single;  // the near leaves as the single-precision kernel reads them
  std::vector<std::uint32_t> stack;
};

// Builds the plan for queries inside the box [lo, hi]. Only a speed-up: any plan gives the same results.
void build_block_plan(const SpatialIndex& index, const Vec3& lo, const Vec3& hi, double h, BlockPlan& plan);

// Reusable per-thread buffers (no allocation once they are large enough).
struct FastScratch {
  struct Candidate {
    double alpha, dx, dy, dz;  // weight and p_i - q
    std::uint32_t index;       // original index, the tie-break of the sort
  };
  std::vector<Candidate> ball;
  // The far nodes bounded for the current query, one row each, in the columns the bound kernel
  // writes (kernels/far_field.hpp).
  struct FarRows {
    std::vector<double> dmin2, c0_lo, c0_hi, c_mid[3], c_box[3], c_ball, magnitude[3];
    std::vector<std::uint32_t> node;
    std::size_t size() const { return size_; }
    void resize(std::size_t n);  // grows the columns only past their largest size so far
    std::size_t size_ = 0;
    kernels::NodeBoundColumns from(std::size_t row);  // the columns from `row` on
    FarFieldBounds operator[](std::size_t row) const;
  };
  struct FarEntry {  // heap entry: how much the node widens the bounds, and its row
    double width;
    std::uint32_t slot;
  };
  FarRows far_rows;             // every far node bounded for the current query
  std::vector<FarEntry> far;    // the ones still bounded: a max-heap on width once refinement begins
  std::vector<std::uint32_t> pending;  // nodes the descent found far, bounded together
  std::vector<kernels::SingleLeaf> single_pending;  // leaves beyond the ball, weighed together in single precision
  std::vector<std::uint32_t> single_held;           // the leaves held in single precision for the current query
  std::vector<std::uint32_t> single_others;         // leaves the single-precision kernel left to double
  std::vector<double> alpha, c0, cx, cy, cz;  // leaf weights; prefix sums over the sorted ball
  std::vector<double> fit_dx, fit_dy, fit_dz, fit_alpha;  // the returned prefix, for the fit
  std::vector<double> heaviest;               // the m largest weights (a min-heap) of the min-support set
  std::vector<std::uint32_t> stack;
};

// Sums over leaves in single precision, as intervals: c0 within c0 -+ c0_error, each c_a (relative
// to q) within c_error[a]; magnitude bounds sum alpha_i |p_i - q| per axis.
struct SingleSums {
  std::size_t leaves = 0;  // how many were summed
  double c0 = 0.0, c0_error = 0.0, c[3] = {0.0, 0.0, 0.0}, c_error[3] = {0.0, 0.0, 0.0}, magnitude[3] = {0.0, 0.0, 0.0};
};

// Pass 1's leaves beyond a query's gathered ball, weighed in single precision (kernels::single_moments,
// about half the cost of double) with the error of kernels::single_moments_bound: bounds only, never
// results. The leaves summed are held, to be weighed again in double where their error matters.
class SingleLeaves {
 public:
  // For query q in its weight scale and gathered ball r2, with the caller's scratch (cleared).
  SingleLeaves(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
               std::vector<kernels::SingleLeaf>& pending, std::vector<std::uint32_t>& held);
  // False where the index or this query's scale leaves float's range: weigh in double.
  bool available() const { return available_; }
  // Defers leaf `node` (beyond the ball) to the next take(); false when not available.
  bool add(std::uint32_t node);
  std::size_t pending() const { return pending_.size(); }
  // Sums the deferred leaves, or the given ones (a block plan's): the node ids of those the kernel
  // would not sum (reaching into the ball, or outside the bound's analysis) go to `others`.
  SingleSums take(std::vector<std::uint32_t>& others);
  SingleSums take(std::span<const kernels::SingleLeaf> leaves, std::vector<std::uint32_t>& others);
  // Every leaf summed since the last clear.
  std::span<const std::uint32_t> leaves() const { return held_; }
  void clear();

 private:
  SinglePoints points_;
  std::vector<kernels::SingleLeaf>& pending_;
  std::vector<std::uint32_t>& held_;
  kernels::SingleQuery query_{};
  bool available_ = false;
};

// The interval of t_1 over every c in the set and c0 in [c0_lo, c0_hi] (c0_lo > 0), padded for its
// own rounding: |c| / c0 for LSP, (c . n) / c0 for DP along the unit vector *dir.
std::pair<double, double> t1_interval(const MomentSet& c, double c0_lo, double c0_hi, const Vec3* dir);

// Squared radius of the ball around q that holds every possible S2 (q's nearest point at squared
// distance d2_min): the fast path weighs it exactly and bounds what lies beyond.
double gathered_ball_squared_radius(double d2_min, const kernels::WeightScale& scale);

// Bounds holding node i's exact share of c0 and of c (relative to q) for query q, from its box (first
// order) and a third-order Taylor expansion about its mean (the kernel of kernels/far_field.hpp on
// one node). Valid for a node beyond the ball project_fast gathers (its squared box distance
// exceeds that ball's).
FarFieldBounds bound_far_node(const SpatialIndex& index, std::uint32_t i, const double q[3], const kernels::WeightScale& scale);

// Distance from q to its m-th nearest point of the indexed cloud (1 <= m), by the exact k-nearest
// descent of the pass-1 min-support rule, ranking by the weights of scale h (> 0, about the
// spacing: weights then stay distinct far out); 0 where m exceeds a quarter of the cloud.
double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h, FastScratch& scratch);

// Projects q onto the indexed cloud (LSP, or DP along the unit vector *direction). Pass 1 is first
// bounded (exact near field, interval far field); where that decides nothing it is evaluated
// exactly through the index. Returns false when a decision lies within rounding of its threshold
// even then, or when S2's ball holds over a quarter of the cloud: the caller runs the direct
// evaluation. On true, `out` equals the direct
// evaluation's result up to floating-point re-association.
// With a plan (built for a box holding q) pass 1 starts from it instead of walking from the root.
bool project_fast(const SpatialIndex& index, const Vec3& q, const Vec3* direction, const ResolvedParams& params,
                  FastScratch& scratch, Projection& out, FastCounters& counters, const BlockPlan* plan = nullptr);

}  // namespace lsproj
