#include "engine/fast_lsp.hpp"

#include "kernels/weights.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace lsproj {

namespace {

constexpr double kUnit = std::numeric_limits<double>::epsilon();
// The fourth-order remainder (units of r) a far node may keep without being opened: on the 1M
// benchmark scan with the paper preset 5e-4 .. 3e-3 measured equal within noise, 1e-2 slower.
constexpr double kOpenTolerance = 1e-3;
// The remainder (units of h) a node may bring into a block's local expansion.
constexpr double kExpansionTolerance = 1e-3;
// The node id of a block's local expansion among the far nodes of a query.
constexpr std::uint32_t kExpansionNode = std::numeric_limits<std::uint32_t>::max();

struct Interval {
  double lo = 0.0, hi = 0.0;
};

// The weight of the kernels for a squared distance (the same operations, so the same bits).
double weight(double d2, const kernels::WeightScale& s) {
  const double u = d2 * s.inv_r2;
  return 1.0 / (s.bias + u * u);
}

Interval divide(Interval num, Interval den) {  // den > 0
  const double a = num.lo / den.lo, b = num.lo / den.hi, c = num.hi / den.lo, d = num.hi / den.hi;
  return {std::min({a, b, c, d}), std::max({a, b, c, d})};
}

Interval widen(Interval v, double relative) {
  const double pad = relative * std::max(std::abs(v.lo), std::abs(v.hi));
  return {v.lo - pad, v.hi + pad};
}

// Three-way answer of "x < eps" for a non-negative x (a distance) in an interval: 1 yes, 0 no,
// -1 unknown. With eps = 0 the answer is no whatever the interval (padding may reach below 0).
int below(Interval x, double eps) {
  if (eps <= 0.0) return 0;
  return x.hi < eps ? 1 : x.lo >= eps ? 0 : -1;
}

// Interval of |x - c| for x in v.
Interval distance_to(Interval v, double c) {
  if (c >= v.lo && c <= v.hi) return {0.0, std::max(v.hi - c, c - v.lo)};
  const double a = std::abs(v.lo - c), b = std::abs(v.hi - c);
  return {std::min(a, b), std::max(a, b)};
}

}  // namespace

// Whether a node's fourth-order remainder in c (kernels::moment_remainder at d = 0, units of r,
// r^2 = 1 / inv_r2) is below `tolerance` for every query at squared distance >= dmin2 from its box:
// C rho^-7 S4 < tolerance with rho^2 = dmin2 / r^2, squared so that the test costs no division or
// root. It only chooses what to open: any answer is exact.
class SeparationTest {
 public:
  SeparationTest(double inv_r2, double tolerance)
      : k_(inv_r2), limit_((tolerance / kernels::kFourthMomentTerm) * (tolerance / kernels::kFourthMomentTerm)) {}
  bool operator()(const IndexNode& nd, double dmin2) const {
    const double u = dmin2 * k_, u2 = u * u, s4 = nd.fourth * k_ * k_;
    return s4 * s4 < limit_ * (u2 * u2 * u2 * u);
  }

 private:
  double k_;
  double limit_;  // (tolerance / ((1/24) sup|D^4 (alpha x)|))^2
};

void FastScratch::FarRows::resize(std::size_t n) {
  size_ = n;
  if (n + kernels::kBoundBatch <= node.size()) return;  // the kernel writes whole batches past the end
  const std::size_t grown = std::max<std::size_t>(n + kernels::kBoundBatch, 2 * node.size());
  for (auto* c : {&dmin2, &c0_lo, &c0_hi, &c_mid[0], &c_mid[1], &c_mid[2], &c_box[0], &c_box[1], &c_box[2], &c_ball,
                  &magnitude[0], &magnitude[1], &magnitude[2]})
    c->resize(grown);
  node.resize(grown);
}

kernels::NodeBoundColumns FastScratch::FarRows::from(std::size_t row) {
  return {dmin2.data() + row,
          c0_lo.data() + row,
          c0_hi.data() + row,
          {c_mid[0].data() + row, c_mid[1].data() + row, c_mid[2].data() + row},
          {c_box[0].data() + row, c_box[1].data() + row, c_box[2].data() + row},
          c_ball.data() + row,
          {magnitude[0].data() + row, magnitude[1].data() + row, magnitude[2].data() + row}};
}

FarFieldBounds FastScratch::FarRows::operator[](std::size_t row) const {
  FarFieldBounds f;
  f.c0_lo = c0_lo[row];
  f.c0_hi = c0_hi[row];
  for (int a = 0; a < 3; ++a) {
    f.c.mid[a] = c_mid[a][row];
    f.c.box[a] = c_box[a][row];
    f.magnitude[a] = magnitude[a][row];
  }
  f.c.ball = c_ball[row];
  return f;
}

namespace {

kernels::FarQuery far_query(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale) {
  const Vec3& o = index.origin();
  return {{q[0], q[1], q[2]}, {o[0], o[1], o[2]}, scale};
}

}  // namespace

FarFieldBounds bound_far_node(const SpatialIndex& index, std::uint32_t i, const double q[3],
                                    const kernels::WeightScale& scale) {
  FastScratch::FarRows rows;
  rows.resize(1);
  kernels::far_node_bounds(index.records(), {&i, 1}, far_query(index, q, scale), 0.0, rows.from(0));
  rows.node[0] = i;
  return rows[0];
}

SingleLeaves::SingleLeaves(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
                           std::vector<kernels::SingleLeaf>& pending, std::vector<std::uint32_t>& held)
    : points_(index.single()), pending_(pending), held_(held) {
  clear();
  const double k = scale.inv_r2 / (points_.scale * points_.scale);
  available_ = points_.available && k >= 1e-30 && k <= 1e30 && scale.bias >= 1e-30;
  if (!available_) return;  // (k may not even fit a float)
  query_ = {{q[0], q[1], q[2]}, r2, scale, points_.scale, static_cast<float>(k), static_cast<float>(scale.bias)};
}

bool SingleLeaves::add(std::uint32_t node) {
  if (!available_) return false;
  pending_.push_back(points_.leaves[node - points_.leaves.front().node]);
  return true;
}

SingleSums SingleLeaves::take(std::vector<std::uint32_t>& others) {
  const SingleSums s = take(pending_, others);
  pending_.clear();
  return s;
}

SingleSums SingleLeaves::take(std::span<const kernels::SingleLeaf> leaves, std::vector<std::uint32_t>& others) {
  SingleSums out;
  others.resize(leaves.size());
  if (!available_) {
    for (std::size_t k = 0; k < leaves.size(); ++k) others[k] = leaves[k].node;
    return out;
  }
  const std::size_t held = held_.size();
  held_.resize(held + leaves.size());
  const kernels::SingleResult r = kernels::single_moments(points_.x, points_.y, points_.z, points_.stride, leaves, query_,
                                                          std::span(held_).subspan(held), others);
  held_.resize(held + r.summed);
  others.resize(r.others);
  if (r.summed == 0) return out;
  const kernels::SingleBound b = kernels::single_moments_bound(points_.stride, r.summed, std::sqrt(r.ratio2) * (1 + 1e-12));
  const double unscale = 1.0 / points_.scale;  // a power of two: exact
  const double c0_hi = r.m.c0 * (1 + b.c0_rel);
  const double reach = std::sqrt(r.reach[0] * r.reach[0] + r.reach[1] * r.reach[1] + r.reach[2] * r.reach[2]);
  out.leaves = r.summed;
  out.c0 = r.m.c0;
  out.c0_error = r.m.c0 * b.c0_rel;
  const double c[3] = {r.m.cx, r.m.cy, r.m.cz};
  for (int a = 0; a < 3; ++a) {
    out.c[a] = c[a] * unscale;
    out.c_error[a] = c0_hi * (b.moment_rel * r.reach[a] + b.position * reach) * (1 + 1e-9) + b.absolute * unscale;
    out.magnitude[a] = c0_hi * r.reach[a] * (1 + 1e-9);
  }
  return out;
}

void SingleLeaves::clear() {
  pending_.clear();
  held_.clear();
}

namespace {

struct PassOne {
  Interval c0;
  MomentSet c;  // holds c (relative to q)
  bool is_exact = false;
  std::size_t n = 0;       // cloud size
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
      : index_(index), q_(q), scale_(scale), query_(far_query(index, q, scale)), r2_(r2), ball_limit_(ball_limit),
        c0_only_(c0_only), s_(s), counters_(counters) {
    clear_scratch();
    s_.stack.assign(1, 0);
    descend();
  }

  // The same, starting from a block plan: its near leaves weighed, its far nodes bounded where
  // they lie beyond this query's ball (else descended into), which skips the walk from the root.
  PassOneBounds(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, double r2,
                std::size_t ball_limit, const BlockPlan& plan, FastScratch& s, FastCounters& counters)
      : index_(index), q_(q), scale_(scale), query_(far_query(index, q, scale)), r2_(r2), ball_limit_(ball_limit),
        c0_only_(false), plan_(&plan), s_(s), counters_(counters) {
    clear_scratch();
    s_.stack.clear();
    weigh_leaves(plan);
    FarFieldBounds expansion;
    if (!plan.expansion.empty()) {
      if (plan.expansion.nearest_squared_distance() > r2_ && plan.expansion.bounds(q_, scale_, expansion)) keep_expansion(expansion);
      else open_expansion();
    }
    bound_nodes(plan.far_nodes);
    descend();
  }

  // Exact once nothing is bounded and no leaf is held in single precision.
  bool exact() const { return s_.far.empty() && single_.leaves().empty(); }
  bool overflowed() const { return s_.ball.size() > ball_limit_; }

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
    while (refine(s_.far.size())) {
    }
  }

  PassOne bounds() const {
    PassOne p;
    p.n = index_.size();
    p.is_exact = exact();
    // The far totals are kept by adding and removing nodes; `drift` pads their rounding. The direct
    // evaluation sums n terms in another order: its result lies within n u sum|terms|.
    const double sum_error = 2.0 * static_cast<double>(p.n) * kUnit;
    const bool far = !s_.far.empty();
    p.c0 = {(near_c0_ + single_c0_ - single_c0_error_ + (far ? far_c0_.lo - drift_ * far_c0_.hi : 0.0)) * (1 - sum_error),
            (near_c0_ + single_c0_ + single_c0_error_ + (far ? far_c0_.hi * (1 + drift_) : 0.0)) * (1 + sum_error)};
    for (int a = 0; a < 3; ++a) {
      const double magnitude = near_abs_[a] + far_abs_[a];
      const double pad = sum_error * magnitude + single_c_error_[a] + (far ? drift_ * (far_abs_[a] + far_c_.box[a] + far_c_.ball) : 0.0);
      p.c.mid[a] = near_c_[a] + single_c_[a] + (far ? far_c_.mid[a] : 0.0);
      p.c.box[a] = pad + (far ? far_c_.box[a] : 0.0);
    }
    p.c.ball = far ? far_c_.ball * (1 + drift_) : 0.0;
    return p;
  }

 private:
  static bool narrower(const FastScratch::FarEntry& a, const FastScratch::FarEntry& b) { return a.width < b.width; }

  // Walks the stack: far nodes are collected and bounded together, the rest weighed or split.
  void descend() {
    while (walk()) {
    }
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
      if (dmin2 > r2_ && (c0_only_ || well_separated(nd, dmin2))) {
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
      const bool open = node == kExpansionNode || !well_separated(index_.nodes()[node], s_.far_rows.dmin2[slot]);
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
    const kernels::NodeBoundTotals t = kernels::far_node_bounds(index_.records(), ids, query_, r2_, rows.from(first));
    far_c0_.lo += t.c0_lo;
    far_c0_.hi += t.c0_hi;
    for (int a = 0; a < 3; ++a) {
      far_c_.mid[a] += t.c_mid[a];
      far_c_.box[a] += t.c_box[a];
      far_abs_[a] += t.magnitude[a];
    }
    far_c_.ball += t.c_ball;
    drift_ += 4 * kUnit * static_cast<double>(t.count);  // as account() per node: a sum of count terms, then one addition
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
    s_.ball.clear();
    s_.far.clear();
    s_.far_rows.resize(0);
  }

  // How much a far node widens the bounds: the refinement opens the widest first. With eps = 0
  // only S2 needs the bounds, through c0; otherwise t_1 does, through c and c0.
  double width(std::uint32_t row) const {
    const FastScratch::FarRows& f = s_.far_rows;
    double box2 = 0.0;
    for (int a = 0; a < 3; ++a) box2 += f.c_box[a][row] * f.c_box[a][row];
    return (f.c0_hi[row] - f.c0_lo[row]) * 0.1 * std::sqrt(r2_) + (c0_only_ ? 0.0 : f.c_ball[row] + std::sqrt(box2));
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
    // (Locals, so that the pushes do not make every iteration reload them: 665 -> 470 cycles a
    // query on the 1M paper driver, which keeps 9 of 220 points.)
    const std::uint32_t* order = index_.order().data() + nd.begin;
    const double* alpha = s_.alpha.data();
    const double edge = edge_alpha_, qx = q_[0], qy = q_[1], qz = q_[2];
    std::vector<FastScratch::Candidate>& ball = s_.ball;
    for (std::size_t k = 0; k < count; ++k)
      if (alpha[k] >= edge) ball.push_back({alpha[k], x[k] - qx, y[k] - qy, z[k] - qz, order[k]});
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
    add_near(kernels::weighted_moments_at(pts.x.subspan(nd.begin, count), pts.y.subspan(nd.begin, count), pts.z.subspan(nd.begin, count), q_, scale_),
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
  double single_c0_ = 0.0, single_c_[3] = {0.0, 0.0, 0.0}, single_c0_error_ = 0.0, single_c_error_[3] = {0.0, 0.0, 0.0};
  SingleLeaves single_{index_, q_, scale_, r2_, s_.single_pending, s_.single_held};
  Interval far_c0_;
  MomentSet far_c_;  // the far field's share of c
  double far_abs_[3] = {0.0, 0.0, 0.0};
  double drift_ = 0.0;  // relative rounding accumulated by the running far totals
};

// Moments of the first n entries of the sorted ball, from the prefix sums.
kernels::Moments prefix_moments(const FastScratch& s, std::size_t n) {
  return {s.c0[n], s.cx[n], s.cy[n], s.cz[n], s.ball[0].alpha};
}

// Number of leading entries of the sorted ball with alpha >= limit.
std::size_t kept_prefix(const FastScratch& s, std::size_t n, double limit) {
  const auto end = s.ball.begin() + static_cast<std::ptrdiff_t>(n);
  return static_cast<std::size_t>(std::partition_point(s.ball.begin(), end, [limit](const auto& c) { return c.alpha >= limit; }) - s.ball.begin());
}

// The first n entries of the sorted ball as the fit reads them.
FitSet prefix_set(FastScratch& s, std::size_t n) {
  s.fit_dx.resize(n);
  s.fit_dy.resize(n);
  s.fit_dz.resize(n);
  s.fit_alpha.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& c = s.ball[k];
    s.fit_dx[k] = c.dx;
    s.fit_dy[k] = c.dy;
    s.fit_dz[k] = c.dz;
    s.fit_alpha[k] = c.alpha;
  }
  return {std::span<const double>(s.fit_dx), std::span<const double>(s.fit_dy), std::span<const double>(s.fit_dz),
          std::span<const double>(s.fit_alpha)};
}

// Sorts the gathered ball by weight (ties by original index), keeps its first `kept` entries (S2)
// and builds their prefix sums.
void sort_ball(FastScratch& s, std::size_t kept) {
  const auto heavier = [](const auto& a, const auto& b) { return a.alpha > b.alpha || (a.alpha == b.alpha && a.index < b.index); };
  if (kept < s.ball.size()) {  // the ball's edge beyond S2 needs no order
    std::nth_element(s.ball.begin(), s.ball.begin() + static_cast<std::ptrdiff_t>(kept), s.ball.end(), heavier);
    s.ball.resize(kept);
  }
  std::sort(s.ball.begin(), s.ball.end(), heavier);
  s.c0.assign(kept + 1, 0.0);
  s.cx.assign(kept + 1, 0.0);
  s.cy.assign(kept + 1, 0.0);
  s.cz.assign(kept + 1, 0.0);
  for (std::size_t k = 0; k < kept; ++k) {
    const auto& c = s.ball[k];
    s.c0[k + 1] = s.c0[k] + c.alpha;
    s.cx[k + 1] = s.cx[k] + c.alpha * c.dx;
    s.cy[k + 1] = s.cy[k] + c.alpha * c.dy;
    s.cz[k + 1] = s.cz[k] + c.alpha * c.dz;
  }
}

// Spec §4's pass-1 min-support set: the m heaviest points of the cloud for q, every point as heavy
// as the m-th kept (ties), into s.ball. A depth-first k-nearest descent (nearer child first) finds
// the m-th weight, a second collects every point at least that heavy. The weights are the kernels'
// (the direct evaluation's bits); a box is skipped only when the weight at its nearest point is
// below the bar, which its points' weights cannot then reach (the rounding is monotone). False when
// the set holds over a quarter of the cloud (weights equal far out): the direct evaluation is cheaper.
bool gather_heaviest(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale, std::size_t m, FastScratch& s) {
  const auto& nodes = index.nodes();
  const CloudView pts = index.points();
  auto& heap = s.heaviest;  // the m largest weights so far, a min-heap
  const auto descend = [&](auto&& visit_leaf, auto&& bar) {
    s.stack.assign(1, 0);
    while (!s.stack.empty()) {
      const std::uint32_t i = s.stack.back();
      s.stack.pop_back();
      const IndexNode& nd = nodes[i];
      if (nd.end == nd.begin || weight(box_min_squared_distance(nd, q), scale) < bar()) continue;
      if (!index.is_leaf(i)) {
        const std::uint32_t a = 2 * i + 1, b = 2 * i + 2;
        const bool a_nearer = box_min_squared_distance(nodes[a], q) <= box_min_squared_distance(nodes[b], q);
        s.stack.push_back(a_nearer ? b : a);
        s.stack.push_back(a_nearer ? a : b);
        continue;
      }
      const std::size_t count = nd.end - nd.begin;
      s.alpha.resize(count);
      kernels::inverse_quartic_weights(pts.x.subspan(nd.begin, count), pts.y.subspan(nd.begin, count), pts.z.subspan(nd.begin, count), q, scale, s.alpha);
      visit_leaf(nd, count);
    }
  };
  heap.clear();
  descend(
      [&](const IndexNode&, std::size_t count) {
        for (std::size_t k = 0; k < count; ++k) {
          if (heap.size() < m) {
            heap.push_back(s.alpha[k]);
            std::push_heap(heap.begin(), heap.end(), std::greater<>());
          } else if (s.alpha[k] > heap.front()) {
            std::pop_heap(heap.begin(), heap.end(), std::greater<>());
            heap.back() = s.alpha[k];
            std::push_heap(heap.begin(), heap.end(), std::greater<>());
          }
        }
      },
      [&] { return heap.size() < m ? -1.0 : heap.front(); });
  const double mth = heap.front();
  s.ball.clear();
  const std::size_t limit = index.size() / 4;
  descend(
      [&](const IndexNode& nd, std::size_t count) {
        const std::uint32_t* order = index.order().data() + nd.begin;
        for (std::size_t k = 0; k < count; ++k)
          if (s.alpha[k] >= mth)
            s.ball.push_back({s.alpha[k], pts.x[nd.begin + k] - q[0], pts.y[nd.begin + k] - q[1], pts.z[nd.begin + k] - q[2], order[k]});
      },
      [&] { return s.ball.size() > limit ? std::numeric_limits<double>::infinity() : mth; });
  return s.ball.size() <= limit;
}

}  // namespace

namespace {

// Pass 1's sums over the whole cloud, leaf by leaf in index order: the same bits whatever the
// bounds opened for this query (the result must not depend on block plans or refinement order).
kernels::Moments exact_pass_one(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale) {
  kernels::Moments total{0.0, 0.0, 0.0, 0.0, 0.0};
  const CloudView pts = index.points();
  for (std::size_t i = index.first_leaf(); i < index.nodes().size(); ++i) {
    const IndexNode& nd = index.nodes()[i];
    const std::size_t count = nd.end - nd.begin;
    if (count == 0) continue;
    const auto x = pts.x.subspan(nd.begin, count), y = pts.y.subspan(nd.begin, count), z = pts.z.subspan(nd.begin, count);
    const auto m = kernels::weighted_moments_at(x, y, z, q, scale);
    total.c0 += m.c0;
    total.cx += m.cx;
    total.cy += m.cy;
    total.cz += m.cz;
  }
  return total;
}

}  // namespace

std::pair<double, double> t1_interval(const MomentSet& c, double c0_lo, double c0_hi, const Vec3* dir) {
  Interval t;
  if (dir) {
    double cn = 0.0, pad = c.ball;
    for (int a = 0; a < 3; ++a) {
      cn += c.mid[a] * (*dir)[a];
      pad += c.box[a] * std::abs((*dir)[a]);
    }
    t = divide({cn - pad, cn + pad}, {c0_lo, c0_hi});
  } else {
    double lo2 = 0.0, hi2 = 0.0;  // |c| over the box: its nearest and farthest points, then the ball
    for (int a = 0; a < 3; ++a) {
      const double nearest = std::max(0.0, std::abs(c.mid[a]) - c.box[a]), farthest = std::abs(c.mid[a]) + c.box[a];
      lo2 += nearest * nearest;
      hi2 += farthest * farthest;
    }
    t = {std::max(0.0, std::sqrt(lo2) - c.ball) / c0_hi, (std::sqrt(hi2) + c.ball) / c0_lo};
  }
  t = widen(t, 1e-12);
  return {t.lo, t.hi};
}

double gathered_ball_squared_radius(double d2_min, const kernels::WeightScale& scale) {
  // alpha_lim of pass 1 is at least alpha_max / 11, so S2 lies in the ball where
  // bias + u^2 <= 11 (bias + u_min^2); a relative margin keeps rounding on the safe side.
  const double u_min = d2_min * scale.inv_r2;
  return std::sqrt(10.0 * scale.bias + 11.0 * u_min * u_min) / scale.inv_r2 * (1.0 + 1e-9);
}

void build_block_plan(const SpatialIndex& index, const Vec3& lo, const Vec3& hi, double h, BlockPlan& plan) {
  plan.expansion.reset(lo, hi, h, index.origin());
  plan.near_leaves.clear();
  plan.near_single.clear();
  plan.far_nodes.clear();
  plan.stack.assign(1, 0);
  const SeparationTest well_separated(1.0 / (h * h), kOpenTolerance);
  const SinglePoints single = index.single();
  while (!plan.stack.empty()) {
    const std::uint32_t i = plan.stack.back();
    plan.stack.pop_back();
    const IndexNode& nd = index.nodes()[i];
    if (nd.end == nd.begin) continue;
    const double d2 = box_to_box_squared_distance(nd, lo, hi);
    if (d2 > 0.0 && plan.expansion.accepts(nd, d2, kExpansionTolerance)) {
      plan.expansion.add(nd, i, d2);
    } else if (d2 > 0.0 && well_separated(nd, d2)) {
      plan.far_nodes.push_back(i);
    } else if (index.is_leaf(i)) {
      plan.near_leaves.push_back(i);
      if (single.available) plan.near_single.push_back(single.leaves[i - index.first_leaf()]);
    } else {
      plan.stack.push_back(2 * i + 2);
      plan.stack.push_back(2 * i + 1);
    }
  }
}

double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h, FastScratch& s) {
  if (m == 0 || m > index.size() / 4) return 0.0;
  const auto scale = kernels::weight_scale(index.nearest_squared_distance(q), h);
  if (!gather_heaviest(index, q, scale, m, s)) return 0.0;
  double d2 = 0.0;
  for (const auto& c : s.ball) d2 = std::max(d2, c.dx * c.dx + c.dy * c.dy + c.dz * c.dz);
  return std::sqrt(d2);
}

bool project_fast(const SpatialIndex& index, const Vec3& q, const Vec3* dir, const ResolvedParams& prm, FastScratch& s,
                  Projection& out, FastCounters& counters, const BlockPlan* plan) {
  ++counters.queries;
  const double qa[3] = {q.x(), q.y(), q.z()};
  const double d2_min = index.nearest_squared_distance(qa);
  const auto scale = kernels::weight_scale(d2_min, prm.h);
  const double alpha_max = weight(d2_min, scale);
  const double r2 = gathered_ball_squared_radius(d2_min, scale);

  // A ball holding much of the cloud (a far query, or h large against the cloud) makes pass 2 as
  // costly as the direct evaluation: leave such queries to it.
  if (box_max_squared_distance(index.nodes()[0], qa) <= r2) {
    ++counters.direct_by_cost;
    return false;
  }
  PassOneBounds pass_one = plan && prm.eps > 0.0 ? PassOneBounds(index, qa, scale, r2, index.size() / 4, *plan, s, counters)
                                                 : PassOneBounds(index, qa, scale, r2, index.size() / 4, prm.eps == 0.0, s, counters);
  if (pass_one.overflowed()) {
    ++counters.direct_by_cost;
    return false;
  }
  // Pass-1 decisions from bounds that are tightened, widest node first, until each is certain or
  // nothing is left to open; what the exact sums leave within rounding goes to the direct path.
  std::size_t kept = 0;
  bool sorted = false, certified = false, counted_exact = false;
  Projection second;  // pass 2, computed exactly on S2 once S2 is known
  int converged2 = -1;
  for (std::size_t round = 0;; ++round) {
    ++counters.refinement_rounds;
    const PassOne p1 = pass_one.bounds();
    if (p1.is_exact && !counted_exact) {
      ++counters.tightened;
      counted_exact = true;
    }
    // Opens more of the far field; past a budget, all of it. False when it was exact already.
    auto tighten = [&] {
      if (p1.is_exact) return false;
      // With eps > 0 each round opens what fails a 4x smaller tolerance (measured 5 % faster than
      // widest-first); with eps = 0 only c0 matters and the widest nodes go first.
      if (round >= 200) pass_one.open_all();
      else if (prm.eps > 0.0) pass_one.refine_to(kOpenTolerance * std::pow(0.25, static_cast<double>(round + 1)));
      else pass_one.refine(std::max<std::size_t>(8, s.far.size() / 32));
      return true;
    };
    const auto [t1_lo, t1_hi] = t1_interval(p1.c, p1.c0.lo, p1.c0.hi, dir);
    const Interval t1{t1_lo, t1_hi};
    auto return_pass_one = [&](StopReason why) {  // pass 1 is the returned pass: exact sums only
      if (prm.fit != Fit::mean) {  // a surface fitted to the whole cloud: the direct evaluation's work
        ++counters.direct_by_cost;
        return false;
      }
      if (!counted_exact) ++counters.tightened;
      ++counters.pass_one_returned;
      kernels::Moments m = exact_pass_one(index, qa, scale);
      m.alpha_max = alpha_max;
      pass_result(m, q, dir, out);
      out.iterations = 1;
      out.support = p1.n;
      out.stop = why;
      return true;
    };
    // K = 1: eps-test against t = 0.
    const int converged1 = below(dir ? distance_to(t1, 0.0) : t1, prm.eps);
    if (converged1 < 0) {
      if (tighten()) continue;
      break;
    }
    if (converged1 == 1) return return_pass_one(StopReason::converged);
    if (!sorted) {
      // S2 = { alpha >= alpha_lim(1) }, alpha_lim monotone in alpha_mean = c0 / N (a few ulps of pad).
      const double n = static_cast<double>(p1.n);
      const double lim_lo = alpha_limit(1, p1.c0.lo / n, alpha_max) * (1 - 8 * kUnit);
      const double lim_hi = alpha_limit(1, p1.c0.hi / n, alpha_max) * (1 + 8 * kUnit);
      if (weight(r2, scale) >= lim_lo) break;  // cannot happen: r2 holds the largest possible S2
      bool ambiguous = false;
      kept = 0;
      std::size_t kept_at_most = 0;
      for (const auto& c : s.ball) {
        ambiguous = ambiguous || (c.alpha >= lim_lo && c.alpha <= lim_hi);
        kept += c.alpha > lim_hi;
        kept_at_most += c.alpha >= lim_lo;
      }
      // Fewer than m kept whatever alpha_lim is: S2 is the m heaviest points (spec §4), certain.
      const bool heaviest = kept_at_most < prm.min_support;
      if (ambiguous && !heaviest) {
        if (tighten()) continue;
        break;
      }
      if (heaviest && p1.n < prm.min_support) return return_pass_one(StopReason::min_support);
      if (prm.max_iters < 2) return return_pass_one(StopReason::max_iters);
      if (heaviest) {
        ++counters.heaviest;
        if (!gather_heaviest(index, qa, scale, prm.min_support, s)) {
          ++counters.direct_by_cost;
          return false;
        }
        kept = s.ball.size();
      }
      counters.certified_decisions += 2;
      sort_ball(s, kept);
      sorted = true;
      pass_result(prefix_moments(s, kept), q, dir, second);
    }
    // K = 2: the eps-test of t_2 against t_1.
    converged2 = below(distance_to(t1, second.t), prm.eps);
    if (converged2 < 0) {
      if (tighten()) continue;
      break;
    }
    ++counters.certified_decisions;
    certified = true;
    break;
  }
  if (!certified) {
    ++counters.fallbacks;
    return false;
  }
  if (converged2 == 1) {
    out = second;
    out.iterations = 2;
    out.support = kept;
    out.stop = StopReason::converged;
    if (prm.fit != Fit::mean) fit_result(prm.fit, prefix_set(s, kept), q, dir, out);
    return true;
  }

  // Pass 2 (not converged) onwards, each set a prefix of the sorted S2; only the returned pass
  // needs its point and direction.
  std::size_t size = kept;
  double t = 0.0;
  for (std::uint32_t K = 2;; ++K) {
    const auto mom = prefix_moments(s, size);
    const double t_k = pass_t(mom, dir);
    auto finish = [&](StopReason why) {
      pass_result(mom, q, dir, out);
      out.iterations = K;
      out.support = size;
      out.stop = why;
      if (prm.fit != Fit::mean) fit_result(prm.fit, prefix_set(s, size), q, dir, out);
      return true;
    };
    if (K > 2 && std::abs(t - t_k) < prm.eps) return finish(StopReason::converged);
    const double limit = alpha_limit(K, mom.c0 / static_cast<double>(size), mom.alpha_max);
    const std::size_t next = kept_prefix(s, size, limit);
    if (next < prm.min_support) return finish(StopReason::min_support);
    if (K >= static_cast<std::uint32_t>(prm.max_iters)) return finish(StopReason::max_iters);
    size = next;
    t = t_k;
  }
}

}  // namespace lsproj
