#include "engine/fast_path/s2_ball.hpp"

#include "engine/fast_path/bound_math.hpp"
#include "engine/select.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

namespace lsproj {
namespace detail {

std::size_t gather_in_index_order(FastScratch& s, const CloudView& pts, const double q[3], double above) {
  // Each leaf's entries are in the index's order already, and leaves hold disjoint ranges of it:
  // ordering the runs by their leaves' first positions orders the set.
  std::sort(s.ball_runs.begin(), s.ball_runs.end(),
            [](const FastScratch::BallRun& a, const FastScratch::BallRun& b) {
              return a.leaf_begin < b.leaf_begin;
            });
  const FastScratch::Ball& b = s.ball;
  if (s.set_at.size() < b.size) {  // the columns only grow: set_of reads the first n
    s.set_dx.resize(b.size);
    s.set_dy.resize(b.size);
    s.set_dz.resize(b.size);
    s.set_alpha.resize(b.size);
    s.set_at.resize(b.size);
  }
  // The weights and positions first, run by run, then the offsets of the kept entries alone.
  const double from = kernels::just_above(above);  // alpha > above: alpha >= from
  std::size_t n = 0;
  for (const FastScratch::BallRun& run : s.ball_runs) {
    const std::span<const double> alpha(b.alpha.data() + run.first, run.count);
    const kernels::KeptColumn weights[] = {{alpha, {s.set_alpha.data() + n, run.count}}};
    n += kernels::keep_rows_in_range(
        alpha, from, kernels::kUnbounded, weights,
        {{b.at.data() + run.first, run.count}, 0, {s.set_at.data() + n, run.count}});
  }
  const double *x = pts.x.data(), *y = pts.y.data(), *z = pts.z.data();
  const double qx = q[0], qy = q[1], qz = q[2];
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t at = s.set_at[k];
    s.set_dx[k] = x[at] - qx;
    s.set_dy[k] = y[at] - qy;
    s.set_dz[k] = z[at] - qz;
  }
  return n;
}

FitSet set_of(const FastScratch& s, std::size_t n) {
  return {std::span<const double>(s.set_dx.data(), n), std::span<const double>(s.set_dy.data(), n),
          std::span<const double>(s.set_dz.data(), n), std::span<const double>(s.set_alpha.data(), n),
          std::span<const std::uint32_t>(s.set_at.data(), n)};
}

kernels::Moments set_moments(const FastScratch& s, std::size_t n) {
  static constexpr double kOrigin[3] = {0.0, 0.0, 0.0};  // the columns are offsets from q already
  const FitSet set = set_of(s, n);
  return kernels::weighted_moments(set.dx, set.dy, set.dz, set.alpha, kOrigin);
}

std::size_t keep_at_least(FastScratch& s, std::size_t n, double limit) {
  const FitSet set = set_of(s, n);
  return kernels::keep_at_least(set.dx, set.dy, set.dz, set.alpha, set.at, limit, s.set_dx, s.set_dy,
                                s.set_dz, s.set_alpha, s.set_at);
}

void append_at_least(FastScratch& s, const IndexNode& nd, double edge) {
  const std::size_t count = nd.end - nd.begin;
  FastScratch::Ball& ball = s.ball;
  const std::size_t first = ball.reserve_more(count);
  const std::span<const double> alpha(s.alpha.data(), count);
  const kernels::KeptColumn weights[] = {{alpha, {ball.alpha.data() + first, count}}};
  ball.size = first + kernels::keep_rows_in_range(alpha, edge, kernels::kUnbounded, weights,
                                                  {{}, nd.begin, {ball.at.data() + first, count}});
  s.end_run(nd.begin, first);
}

namespace {

constexpr double kHintMargin = 1.1;  // the guessed ball's squared radius over the last m-th distance's

// Depth-first over the nodes whose nearest point weighs at least bar() (nearer child first), each
// leaf's weights into s.alpha for visit_leaf. A box is skipped only when the weight at its nearest
// point is below the bar, which its points' weights cannot then reach (the rounding is monotone).
template <typename VisitLeaf, typename Bar>
void heaviest_first_descent(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                            FastScratch& s, VisitLeaf&& visit_leaf, Bar&& bar) {
  const auto& nodes = index.nodes();
  const CloudView pts = index.points();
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
    kernels::inverse_quartic_weights(pts.x.subspan(nd.begin, count), pts.y.subspan(nd.begin, count),
                                     pts.z.subspan(nd.begin, count), q, scale, s.alpha);
    visit_leaf(nd);
  }
}

// The squared distance at which the weight is alpha (> 0).
double squared_distance_of(double alpha, const kernels::WeightScale& scale) {
  return std::sqrt(std::max(0.0, 1.0 / alpha - scale.bias)) / scale.inv_r2;
}

// Squared distances around the one at which the weight crosses `bar`: a box nearer than `inside`
// may hold a point that heavy and one farther than `outside` cannot (each checked with the weight
// itself, which is monotone), so only boxes between them need the weight (a division).
struct BarDistances {
  double inside = -1.0, outside = std::numeric_limits<double>::infinity();
  BarDistances(double bar, const kernels::WeightScale& scale) {
    const double d2 = squared_distance_of(bar, scale);
    if (const double in = d2 * (1.0 - 1e-9); weight(in, scale) >= bar) inside = in;
    if (const double out = d2 * (1.0 + 1e-9) + std::numeric_limits<double>::min(); weight(out, scale) < bar)
      outside = out;
  }
  bool may_reach(double box_d2, const kernels::WeightScale& scale, double bar) const {
    return box_d2 <= inside || (box_d2 <= outside && weight(box_d2, scale) >= bar);
  }
};

// Every point at least as heavy as `bar` into the ball (cleared first), leaf by leaf in the index's
// order (the lower child first: the bar is fixed, so nearness would only cost distances); false,
// with the ball incomplete, once it holds over a quarter of the cloud.
bool gather_at_least(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                     double bar, FastScratch& s) {
  const auto& nodes = index.nodes();
  const CloudView pts = index.points();
  const std::size_t limit = index.size() / 4;
  const BarDistances reach(bar, scale);
  s.clear_ball();
  s.stack.assign(1, 0);
  while (!s.stack.empty() && s.ball.size <= limit) {
    const std::uint32_t i = s.stack.back();
    s.stack.pop_back();
    const IndexNode& nd = nodes[i];
    if (nd.end == nd.begin || !reach.may_reach(box_min_squared_distance(nd, q), scale, bar)) continue;
    if (!index.is_leaf(i)) {
      s.stack.push_back(2 * i + 2);
      s.stack.push_back(2 * i + 1);
      continue;
    }
    const std::size_t count = nd.end - nd.begin;
    s.alpha.resize(count);
    kernels::inverse_quartic_weights(pts.x.subspan(nd.begin, count), pts.y.subspan(nd.begin, count),
                                     pts.z.subspan(nd.begin, count), q, scale, s.alpha);
    append_at_least(s, nd, bar);
  }
  return s.ball.size <= limit;
}

// A bracket of the m-th largest weight of a ball (every entry at least `edge`, the weight at squared
// distance r2) from one count: on a surface the count within a distance grows about as its square,
// which guesses the m-th's, and the weights a few entries either side of it are counted.
KeyBracket guessed_bracket(std::span<const double> alpha, std::size_t m, double edge, double r2,
                           const kernels::WeightScale& scale) {
  const KeyBracket all{edge, 2.0, alpha.size(), 0};  // weights are at most 1 (kernels/weights.hpp)
  const double d2 = r2 * static_cast<double>(m) / static_cast<double>(alpha.size());
  const double spread = std::min(0.5, 20.0 / static_cast<double>(m));
  return narrowed(alpha, m, all, weight(d2 * (1.0 + spread), scale), weight(d2 * (1.0 - spread), scale));
}

// The min-support set from a guessed ball: every point at least as heavy as the weight at squared
// distance r2 gathered, the m-th weight among them selected, the rest dropped. Valid where the ball
// holds m points and the m-th weighs more than the ball's edge (points beyond it weigh at most
// that); the ball doubles otherwise, a few times. False when that did not succeed.
bool heaviest_in_guessed_ball(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                              std::size_t m, double r2, FastScratch& s) {
  for (int attempt = 0; attempt < 3; ++attempt, r2 *= 2.0) {
    const double edge = weight(r2, scale);
    if (!gather_at_least(index, q, scale, edge, s)) return false;
    if (s.ball.size < m) continue;
    const std::span<const double> alpha(s.ball.alpha.data(), s.ball.size);
    s.heaviest.resize(alpha.size());
    const double mth = kth_largest(alpha, m, guessed_bracket(alpha, m, edge, r2, scale), s.heaviest);
    if (!(mth > edge)) continue;  // points as heavy as the m-th may lie beyond the ball
    s.heaviest_bar = mth;
    return true;
  }
  return false;
}

}  // namespace

// From the last set's m-th distance where there was one; otherwise a k-nearest descent (a min-heap
// of the m largest weights) finds the m-th weight, and a second collects every point at least that
// heavy. The weights are the kernels' (the direct evaluation's bits).
bool gather_heaviest(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                     std::size_t m, FastScratch& s) {
  if (s.heaviest_d2 > 0.0 && heaviest_in_guessed_ball(index, q, scale, m, kHintMargin * s.heaviest_d2, s)) {
    s.heaviest_d2 = squared_distance_of(s.heaviest_bar, scale);
    return true;
  }
  auto& heap = s.heaviest;  // the m largest weights so far, a min-heap
  heap.clear();
  heaviest_first_descent(
      index, q, scale, s,
      [&](const IndexNode& nd) {
        for (std::size_t k = 0; k < nd.end - nd.begin; ++k) {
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
  s.heaviest_bar = heap.front();
  s.heaviest_d2 = squared_distance_of(s.heaviest_bar, scale);
  return gather_at_least(index, q, scale, s.heaviest_bar, s);
}

}  // namespace detail

using namespace detail;

double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h,
                            FastScratch& s) {
  if (m == 0 || m > index.size() / 4) return 0.0;
  const auto scale = kernels::weight_scale(index.nearest_squared_distance(q), h);
  if (!gather_heaviest(index, q, scale, m, s)) return 0.0;
  const CloudView pts = index.points();
  double d2 = 0.0;
  const FastScratch::Ball& b = s.ball;
  for (std::size_t k = 0; k < b.size; ++k)
    if (b.alpha[k] >= s.heaviest_bar) {
      const double dx = pts.x[b.at[k]] - q[0], dy = pts.y[b.at[k]] - q[1], dz = pts.z[b.at[k]] - q[2];
      d2 = std::max(d2, dx * dx + dy * dy + dz * dz);
    }
  return std::sqrt(d2);
}

}  // namespace lsproj
