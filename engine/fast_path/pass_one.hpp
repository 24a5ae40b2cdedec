// Pass 1 of the fast path: the exact near field plus interval bounds on the far field, tightened
// until a decision is certain, and pass 1's exact sums where it is the returned pass.
#pragma once

#include "engine/fast_path/block_plan.hpp"
#include "engine/fast_path/bound_math.hpp"
#include "engine/fast_path/fast_scratch.hpp"
#include "engine/fast_path/s2_ball.hpp"
#include "engine/fast_path/single_leaves.hpp"

#include <utility>

namespace lsproj {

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
FarFieldBounds bound_far_node(const SpatialIndex& index, std::uint32_t i, const double q[3],
                              const kernels::WeightScale& scale);

namespace detail {

// Pass 1's sums over the whole cloud, leaf by leaf in index order: the same bits whatever the
// bounds opened for this query (the result must not depend on block plans or refinement order).
kernels::Moments exact_pass_one(const SpatialIndex& index, const double q[3],
                                const kernels::WeightScale& scale);

struct PassOne {
  Interval c0;
  MomentSet c;  // holds c (relative to q)
  bool is_exact = false;
  std::size_t n = 0;  // cloud size
};

// Pass 1 as exact near field plus bounded far field. Every leaf whose box reaches into the ball of
// squared radius r2 is weighed exactly (its points inside the ball gathered as S2 candidates); the
// other leaves it weighs are summed in single precision with an error bound (SingleLeaves), and
// every other node is kept whole with intervals for its share of c0 and c. The refinement opens
// nodes (and at last re-weighs the single-precision leaves in double), so bounds tighten where they
// matter until a decision is certain.
class PassOneBounds {
 public:
  // Gathering stops early once the ball holds more than ball_limit points (see overflowed()).
  // c0_only: order the refinement by the c0 bounds alone (eps = 0: no decision reads t_1).
  PassOneBounds(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
                std::size_t ball_limit, bool c0_only, FastScratch& s, FastCounters& counters)
      : index_(index),
        q_(q),
        scale_(scale),
        query_(far_query(index, q, scale)),
        r2_(r2),
        ball_limit_(ball_limit),
        c0_only_(c0_only),
        s_(s),
        counters_(counters) {
    clear_scratch();
    s_.stack.assign(1, 0);
    descend();
  }

  // The same, starting from a block plan: its near leaves weighed, its far nodes bounded where
  // they lie beyond this query's ball (else descended into), which skips the walk from the root.
  PassOneBounds(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
                std::size_t ball_limit, const BlockPlan& plan, FastScratch& s, FastCounters& counters)
      : index_(index),
        q_(q),
        scale_(scale),
        query_(far_query(index, q, scale)),
        r2_(r2),
        ball_limit_(ball_limit),
        c0_only_(false),
        plan_(&plan),
        s_(s),
        counters_(counters) {
    clear_scratch();
    s_.stack.clear();
    weigh_leaves(plan);
    FarFieldBounds expansion;
    if (!plan.expansion.empty()) {
      if (plan.expansion.nearest_squared_distance() > r2_ && plan.expansion.bounds(q_, scale_, expansion))
        keep_expansion(expansion);
      else
        open_expansion();
    }
    bound_nodes(plan.far_nodes);
    descend();
  }

  // Exact once nothing is bounded and no leaf is held in single precision.
  bool exact() const { return s_.far.empty() && single_.leaves().empty(); }
  bool overflowed() const { return s_.ball.size > ball_limit_; }

  // Opens up to `count` of the widest far nodes; false when nothing is left to open. With no far
  // node left, the leaves held in single precision are weighed again in double.
  bool refine(std::size_t count) {
    if ((s_.far.empty() || single_dominates()) && weigh_single_exactly()) return true;
    if (!heap_) {  // most queries never refine: widths are only computed here
      for (auto& e : s_.far) e.width = width(e.slot);
      std::make_heap(s_.far.begin(), s_.far.end(), narrower);
    }
    heap_ = true;
    for (std::size_t k = 0; k < count && !s_.far.empty(); ++k) {
      std::pop_heap(s_.far.begin(), s_.far.end(), narrower);
      const std::uint32_t slot = s_.far.back().slot, i = s_.far_rows.node[slot];
      account(slot, -1.0);
      s_.far.pop_back();
      open(i);
      descend();
    }
    return !s_.far.empty();
  }

  // Opens a far entry taken out of the totals: the expansion's nodes are bounded, a leaf is
  // weighed, an inner node's children go to the descent's stack.
  void open(std::uint32_t i) {
    if (i == kExpansionNode) {
      open_expansion();
    } else if (index_.is_leaf(i)) {
      weigh_leaf(i);
    } else {
      s_.stack.push_back(2 * i + 2);
      s_.stack.push_back(2 * i + 1);
    }
  }

  void open_all() {
    while (refine(s_.far.size())) {}
  }

  PassOne bounds() const {
    PassOne p;
    p.n = index_.size();
    p.is_exact = exact();
    // The far totals are kept by adding and removing nodes; `drift` pads their rounding. The direct
    // evaluation sums n terms in another order: its result lies within n u sum|terms|.
    const double sum_error = 2.0 * static_cast<double>(p.n) * kUnit;
    const bool far = !s_.far.empty();
    p.c0 = {(near_c0_ + single_c0_ - single_c0_error_ + (far ? far_c0_.lo - drift_ * far_c0_.hi : 0.0)) *
                (1 - sum_error),
            (near_c0_ + single_c0_ + single_c0_error_ + (far ? far_c0_.hi * (1 + drift_) : 0.0)) *
                (1 + sum_error)};
    for (int a = 0; a < 3; ++a) {
      const double magnitude = near_abs_[a] + far_abs_[a];
      const double pad = sum_error * magnitude + single_c_error_[a] +
                         (far ? drift_ * (far_abs_[a] + far_c_.box[a] + far_c_.ball) : 0.0);
      p.c.mid[a] = near_c_[a] + single_c_[a] + (far ? far_c_.mid[a] : 0.0);
      p.c.box[a] = pad + (far ? far_c_.box[a] : 0.0);
    }
    p.c.ball = far ? far_c_.ball * (1 + drift_) : 0.0;
    return p;
  }

 private:
  static bool narrower(const FastScratch::FarEntry& a, const FastScratch::FarEntry& b) {
    return a.width < b.width;
  }

  // Walks the stack: far nodes are collected and bounded together, the rest weighed or split.
  void descend() {
    while (walk()) {}
    weigh_deferred();
  }

  // One pass of the descent; true when bounding the far nodes it found sent some back to the stack.
  bool walk() {
    const auto& nodes = index_.nodes();
    s_.pending.clear();
    while (!s_.stack.empty() && !overflowed()) {
      const std::uint32_t i = s_.stack.back();
      s_.stack.pop_back();
      const IndexNode& nd = nodes[i];
      if (nd.end == nd.begin) continue;
      const double dmin2 = box_min_squared_distance(nd, q_);
      if (dmin2 > r2_ && (c0_only_ ? narrow_in_c0(nd, dmin2) : well_separated(nd, dmin2))) {
        s_.pending.push_back(i);
      } else if (index_.is_leaf(i)) {
        weigh_leaf(i);
      } else {
        s_.stack.push_back(2 * i + 2);
        s_.stack.push_back(2 * i + 1);
      }
    }
    if (s_.pending.empty()) return false;
    bound_nodes(s_.pending);
    return !s_.stack.empty() && !overflowed();
  }

  // Nodes not well separated get opened during the descent, which is cheaper than bounding them
  // and opening them in the refinement rounds later.
  bool well_separated(const IndexNode& nd, double dmin2) const { return separated_(nd, dmin2); }
  // With eps = 0 only c0 is bounded: a node whose share of it is uncertain by more than the
  // tolerance (its count times the weight's spread over its box) is opened in the descent, so that
  // few queries need refinement rounds (each rescans the ball).
  bool narrow_in_c0(const IndexNode& nd, double dmin2) const {
    const double spread = weight(dmin2, scale_) - weight(box_max_squared_distance(nd, q_), scale_);
    return static_cast<double>(nd.end - nd.begin) * spread <= c0_tolerance_;
  }

 public:
  // Tightens to a smaller opening tolerance: every far entry that fails it is opened (the block
  // expansion always), and the descent below it uses it. False when nothing was left to open.
  bool refine_to(double tolerance) {
    if ((s_.far.empty() || single_dominates()) && weigh_single_exactly()) return true;
    if (s_.far.empty()) return false;
    separated_ = SeparationTest(scale_.inv_r2, tolerance);
    opened_.clear();
    std::size_t kept = 0;
    for (std::size_t k = 0; k < s_.far.size(); ++k) {
      const std::uint32_t slot = s_.far[k].slot, node = s_.far_rows.node[slot];
      const bool open =
          node == kExpansionNode || !well_separated(index_.nodes()[node], s_.far_rows.dmin2[slot]);
      if (open) {
        account(slot, -1.0);
        opened_.push_back(node);
      } else {
        s_.far[kept++] = s_.far[k];
      }
    }
    s_.far.resize(kept);
    for (const std::uint32_t i : opened_) open(i);
    descend();
    return true;
  }

 private:
  std::vector<std::uint32_t> opened_;

  // Bounds the nodes (kernels/far_field.hpp) and keeps those beyond the ball as far entries; the
  // ones the ball reaches go to the descent's stack.
  void bound_nodes(std::span<const std::uint32_t> ids) {
    FastScratch::FarRows& rows = s_.far_rows;
    const std::size_t first = rows.size();
    rows.resize(first + ids.size());
    // The kernel's totals, not the rows just written, feed the sums (reading them back stalls).
    const kernels::NodeBoundTotals t =
        kernels::far_node_bounds(index_.records(), ids, query_, r2_, rows.from(first));
    far_c0_.lo += t.c0_lo;
    far_c0_.hi += t.c0_hi;
    for (int a = 0; a < 3; ++a) {
      far_c_.mid[a] += t.c_mid[a];
      far_c_.box[a] += t.c_box[a];
      far_abs_[a] += t.magnitude[a];
    }
    far_c_.ball += t.c_ball;
    drift_ += 4 * kUnit *
              static_cast<double>(t.count);  // as account() per node: a sum of count terms, then one addition
    counters_.nodes_bounded += t.count;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const std::size_t row = first + k;
      if (t.count == ids.size() || rows.dmin2[row] > r2_) {
        rows.node[row] = ids[k];
        enter(row);
      } else {
        s_.stack.push_back(ids[k]);
      }
    }
  }

  // The block's local expansion, kept as one far entry until the refinement opens it.
  void keep_expansion(const FarFieldBounds& b) {
    ++counters_.expansions;
    FastScratch::FarRows& rows = s_.far_rows;
    const std::size_t row = rows.size();
    rows.resize(row + 1);
    rows.node[row] = kExpansionNode;
    rows.dmin2[row] = plan_->expansion.nearest_squared_distance();
    rows.c0_lo[row] = b.c0_lo;
    rows.c0_hi[row] = b.c0_hi;
    for (int a = 0; a < 3; ++a) {
      rows.c_mid[a][row] = b.c.mid[a];
      rows.c_box[a][row] = b.c.box[a];
      rows.magnitude[a][row] = b.magnitude[a];
    }
    rows.c_ball[row] = b.c.ball;
    keep(row);
  }

  // The expansion's nodes, bounded one by one (or descended into where this query's ball reaches them).
  void open_expansion() { bound_nodes(plan_->expansion.nodes()); }

  // Adds a row's far node to the totals and to the refinement's entries.
  void keep(std::size_t row) {
    account(row, 1.0);
    enter(row);
  }

  // Makes a row (already in the totals) a far entry of the refinement.
  void enter(std::size_t row) {
    const auto slot = static_cast<std::uint32_t>(row);
    s_.far.push_back({heap_ ? width(slot) : 0.0, slot});
    if (heap_) std::push_heap(s_.far.begin(), s_.far.end(), narrower);
  }

  void clear_scratch() {
    s_.clear_ball();
    s_.far.clear();
    s_.far_rows.resize(0);
  }

  // How much a far node widens the bounds: the refinement opens the widest first. With eps = 0
  // only S2 needs the bounds, through c0; otherwise t_1 does, through c and c0.
  double width(std::uint32_t row) const {
    const FastScratch::FarRows& f = s_.far_rows;
    double box2 = 0.0;
    for (int a = 0; a < 3; ++a) box2 += f.c_box[a][row] * f.c_box[a][row];
    return (f.c0_hi[row] - f.c0_lo[row]) * 0.1 * std::sqrt(r2_) +
           (c0_only_ ? 0.0 : f.c_ball[row] + std::sqrt(box2));
  }

  // Adds (sign 1) or removes (sign -1) a far node's intervals from the running totals.
  void account(std::size_t row, double sign) {
    const FastScratch::FarRows& f = s_.far_rows;
    far_c0_.lo += sign * f.c0_lo[row];
    far_c0_.hi += sign * f.c0_hi[row];
    for (int a = 0; a < 3; ++a) {
      far_c_.mid[a] += sign * f.c_mid[a][row];
      far_c_.box[a] += sign * f.c_box[a][row];
      far_abs_[a] += sign * f.magnitude[a][row];
    }
    far_c_.ball += sign * f.c_ball[row];
    drift_ += 4 * kUnit;
  }

  // A leaf beyond the ball is deferred to single precision where it is available.
  void weigh_leaf(std::uint32_t i) {
    if (box_min_squared_distance(index_.nodes()[i], q_) > r2_ && single_.add(i)) return;
    weigh_leaf_double(i);
  }

  // A leaf weighed in double: into the near sums, and its points in the ball kept as S2 candidates.
  void weigh_leaf_double(std::uint32_t i) {
    const IndexNode& nd = index_.nodes()[i];
    if (box_min_squared_distance(nd, q_) > r2_) return weigh_exactly(nd);
    weigh_ball_leaf(i);
  }

  void weigh_ball_leaf(std::uint32_t i) {
    const IndexNode& nd = index_.nodes()[i];
    // A leaf reaching into the ball keeps its weights: its S2 candidates.
    ++counters_.leaves_weighed;
    const std::size_t count = nd.end - nd.begin;
    const CloudView pts = index_.points();
    const std::span<const double> x = pts.x.subspan(nd.begin, count), y = pts.y.subspan(nd.begin, count),
                                  z = pts.z.subspan(nd.begin, count);
    s_.alpha.resize(count);
    add_near(kernels::weighted_moments_at(x, y, z, q_, scale_, s_.alpha), reach(nd));
    // The ball's points by their weights (the weight's rounding is monotone in the distance): this
    // keeps the ball and at most some points on its edge, whose weight alpha(r2) is below any S2's.
    append_at_least(s_, nd, edge_alpha_);
  }

  // A block plan's near leaves: those beyond the ball in single precision where it is available.
  void weigh_leaves(const BlockPlan& plan) {
    if (!single_.available() || plan.near_single.size() != plan.near_leaves.size()) {
      for (const std::uint32_t i : plan.near_leaves) weigh_leaf_double(i);
      return;
    }
    add_single(single_.take(plan.near_single, s_.single_others));
    for (const std::uint32_t i : s_.single_others) weigh_leaf_double(i);
  }

  // Whether the single-precision sums' error is a fair share (a quarter) of the far field's width,
  // in c0 or in c: then weighing them exactly tightens the bounds more than opening far nodes.
  bool single_dominates() const {
    double far_c = far_c_.ball, single_c = 0.0;
    for (int a = 0; a < 3; ++a) {
      far_c += far_c_.box[a];
      single_c += single_c_error_[a];
    }
    return 8.0 * single_c0_error_ > far_c0_.hi - far_c0_.lo || 4.0 * single_c > far_c;
  }

  // The single-precision leaves weighed in double instead; false when there were none.
  bool weigh_single_exactly() {
    if (single_.leaves().empty()) return false;
    single_c0_ = single_c0_error_ = 0.0;
    for (int a = 0; a < 3; ++a) single_c_[a] = single_c_error_[a] = 0.0;
    for (const std::uint32_t i : single_.leaves()) weigh_exactly(index_.nodes()[i]);
    single_.clear();
    return true;
  }

  // The leaves deferred to single precision into the single-precision sums.
  void weigh_deferred() {
    if (single_.pending() == 0) return;
    add_single(single_.take(s_.single_others));
    for (const std::uint32_t i : s_.single_others) weigh_leaf_double(i);
  }

  void add_single(const SingleSums& m) {
    counters_.leaves_weighed += m.leaves;
    single_c0_ += m.c0;
    single_c0_error_ += m.c0_error;
    for (int a = 0; a < 3; ++a) {
      single_c_[a] += m.c[a];
      single_c_error_[a] += m.c_error[a];
      near_abs_[a] += m.magnitude[a];
    }
  }

  struct Reach {
    double v[3];  // per axis, the farthest |p - q| of a box
  };
  Reach reach(const IndexNode& nd) const {
    Reach r;
    for (int a = 0; a < 3; ++a) r.v[a] = std::max(std::abs(nd.lo[a] - q_[a]), std::abs(nd.hi[a] - q_[a]));
    return r;
  }

  // A leaf beyond the ball into the near sums, in double.
  void weigh_exactly(const IndexNode& nd) {
    ++counters_.leaves_weighed;
    const CloudView pts = index_.points();
    const std::size_t count = nd.end - nd.begin;
    add_near(kernels::weighted_moments_at(pts.x.subspan(nd.begin, count), pts.y.subspan(nd.begin, count),
                                          pts.z.subspan(nd.begin, count), q_, scale_),
             reach(nd));
  }

  void add_near(const kernels::Moments& m, const Reach& r) {
    near_c0_ += m.c0;
    near_c_[0] += m.cx;
    near_c_[1] += m.cy;
    near_c_[2] += m.cz;
    // sum alpha_i |p_i - q| only pads rounding: c0 times the farthest reach bounds it.
    for (int a = 0; a < 3; ++a) near_abs_[a] += m.c0 * r.v[a] * (1 + 1e-9);
  }

  const SpatialIndex& index_;
  const double* q_;
  kernels::WeightScale scale_;
  kernels::FarQuery query_;
  SeparationTest separated_{scale_.inv_r2, kOpenTolerance};  // the opening tolerance of the descent
  double c0_tolerance_ = kC0OpenTolerance * static_cast<double>(index_.size());
  double r2_;
  double edge_alpha_ = weight(r2_, scale_);  // the weight at the ball's edge
  std::size_t ball_limit_;
  bool c0_only_;
  const BlockPlan* plan_ = nullptr;
  bool heap_ = false;  // s_.far is a heap once refinement has begun
  FastScratch& s_;
  FastCounters& counters_;
  double near_c0_ = 0.0, near_c_[3] = {0.0, 0.0, 0.0}, near_abs_[3] = {0.0, 0.0, 0.0};
  // The single-precision leaves' sums and what they may be off by (every add_single since the last
  // weigh_single_exactly).
  double single_c0_ = 0.0, single_c_[3] = {0.0, 0.0, 0.0}, single_c0_error_ = 0.0,
         single_c_error_[3] = {0.0, 0.0, 0.0};
  SingleLeaves single_{index_, q_, scale_, r2_, s_.single_pending, s_.single_held};
  Interval far_c0_;
  MomentSet far_c_;  // the far field's share of c
  double far_abs_[3] = {0.0, 0.0, 0.0};
  double drift_ = 0.0;  // relative rounding accumulated by the running far totals
};

}  // namespace detail
}  // namespace lsproj
