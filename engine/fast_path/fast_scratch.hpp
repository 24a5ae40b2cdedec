// The fast path's per-thread buffers and its counters of what it decided from bounds.
#pragma once

#include "engine/fast_path/far_field.hpp"
#include "engine/point_normals.hpp"
#include "kernels/far_field.hpp"
#include "kernels/weights.hpp"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace lsproj {

// What the fast path decided from bounds, and where it could not.
struct FastCounters {
  std::size_t queries = 0;
  std::size_t certified_decisions =
      0;                      // pass-1 decisions proved by the bounds (eps at K = 1, S2, eps at K = 2)
  std::size_t tightened = 0;  // queries whose pass 1 was evaluated exactly (opened completely, or returned)
  std::size_t fallbacks = 0;  // queries handed to the direct evaluation (a tie within rounding)
  std::size_t direct_by_cost =
      0;  // queries whose S2 ball holds over a quarter of the cloud: direct is cheaper
  std::size_t leaves_weighed =
      0;  // leaves weighed in pass 1 (those beyond the ball in single precision where they can be)
  std::size_t nodes_bounded = 0;  // far-field nodes bounded in pass 1
  std::size_t refinement_rounds = 0;
  std::size_t expansions = 0;  // queries that took a block's far field from its local expansion
  std::size_t heaviest = 0;    // queries whose S2 is the m heaviest points (min-support at pass 1, spec §4)
  std::size_t heaviest_first = 0;  // of those, the ones certain before any far-field bound
  std::size_t pass_one_returned =
      0;  // of `tightened`, those returning pass 1 (eps at K = 1, max-iters 1, cloud below m)
  void add(const FastCounters& o) {
    pass_one_returned += o.pass_one_returned;
    heaviest += o.heaviest;
    heaviest_first += o.heaviest_first;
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

// Reusable per-thread buffers (no allocation once they are large enough).
struct FastScratch {
  // The gathered ball, leaf by leaf: weights and positions in the index in columns (the counts over
  // the weights vectorise; the offsets are computed for the set only). The columns only grow; the
  // first `size` entries are the ball.
  struct Ball {
    std::vector<double> alpha;
    std::vector<std::uint32_t> at;
    std::size_t size = 0;
    // Room for n more entries past `size`; returns the first of them.
    std::size_t reserve_more(std::size_t n) {
      if (alpha.size() < size + n) {
        const std::size_t grown = std::max(2 * alpha.size(), size + n);
        alpha.resize(grown);
        at.resize(grown);
      }
      return size;
    }
  };
  // The entries one leaf added to the ball, in the leaf's (the index's) order.
  struct BallRun {
    std::uint32_t leaf_begin;    // the leaf's first position in the index: the runs' sort key
    std::uint32_t first, count;  // where its entries lie in `ball`
  };
  Ball ball;
  std::vector<BallRun> ball_runs;  // one per leaf that added entries
  // Records the entries added to the ball since `first` as the run of the leaf starting at `begin`.
  void end_run(std::size_t leaf_begin, std::size_t first) {
    if (ball.size > first)
      ball_runs.push_back({static_cast<std::uint32_t>(leaf_begin), static_cast<std::uint32_t>(first),
                           static_cast<std::uint32_t>(ball.size - first)});
  }
  void clear_ball() {
    ball.size = 0;
    ball_runs.clear();
  }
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
  FarRows far_rows;                    // every far node bounded for the current query
  std::vector<FarEntry> far;           // the ones still bounded: a max-heap on width once refinement begins
  std::vector<std::uint32_t> pending;  // nodes the descent found far, bounded together
  std::vector<kernels::SingleLeaf>
      single_pending;                        // leaves beyond the ball, weighed together in single precision
  std::vector<std::uint32_t> single_held;    // the leaves held in single precision for the current query
  std::vector<std::uint32_t> single_others;  // leaves the single-precision kernel left to double
  std::vector<double> alpha;                 // leaf weights
  // S2 on, in the index's order: offsets, weights and positions in the index; the columns only
  // grow, the set is their front (detail::set_of)
  std::vector<double> set_dx, set_dy, set_dz, set_alpha;
  std::vector<std::uint32_t> set_at;
  PointNormals normals;          // the index's points' normals, where the fit weighs by them
  std::vector<double> heaviest;  // the m largest weights (a min-heap) of the min-support set
  double heaviest_bar = 0.0;     // the m-th weight of the last min-support set
  double heaviest_d2 = 0.0;      // its squared distance from its query (0: none yet)
  // Queries until the next try of the m heaviest before pass 1's bounds (FastQuery::heaviest_first):
  // after a try that pass 1 was needed for, the next 31 go to the bounds directly.
  std::uint32_t heaviest_skip = 0;
  std::vector<double> fit_weights;  // the fit's weights at its smaller scales
  std::vector<std::uint32_t> stack;
};

}  // namespace lsproj
