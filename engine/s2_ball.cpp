#include "engine/s2_ball.hpp"

#include "engine/bound_math.hpp"

#include <algorithm>
#include <functional>
#include <utility>

namespace lsproj {
namespace detail {

std::size_t gather_in_index_order(FastScratch& s, double above) {
  // Each leaf's entries are in the index's order already, and leaves hold disjoint ranges of it:
  // ordering the runs by their leaves' first positions orders the set.
  std::sort(s.ball_runs.begin(), s.ball_runs.end(),
            [](const FastScratch::BallRun& a, const FastScratch::BallRun& b) {
              return a.leaf_begin < b.leaf_begin;
            });
  const FastScratch::Ball& b = s.ball;
  s.set_dx.resize(b.size);
  s.set_dy.resize(b.size);
  s.set_dz.resize(b.size);
  s.set_alpha.resize(b.size);
  s.set_at.resize(b.size);
  std::size_t n = 0;
  for (const FastScratch::BallRun& run : s.ball_runs) {
    // No branch: a dropped entry is overwritten by the next.
    for (std::size_t k = run.first; k < run.first + run.count; ++k) {
      s.set_dx[n] = b.dx[k];
      s.set_dy[n] = b.dy[k];
      s.set_dz[n] = b.dz[k];
      s.set_alpha[n] = b.alpha[k];
      s.set_at[n] = b.at[k];
      n += b.alpha[k] > above;
    }
  }
  s.set_dx.resize(n);
  s.set_dy.resize(n);
  s.set_dz.resize(n);
  s.set_alpha.resize(n);
  s.set_at.resize(n);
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
  // The positions first: the kernel overwrites the weights they are kept by.
  kernels::keep_positions_at_least(set.alpha, limit, set.at, s.set_at);
  return kernels::keep_at_least(set.dx, set.dy, set.dz, set.alpha, limit, s.set_dx, s.set_dy, s.set_dz,
                                s.set_alpha);
}

// Spec §4's pass-1 min-support set: the m heaviest points of the cloud for q, every point as heavy
// as the m-th kept (ties), into s.ball. A depth-first k-nearest descent (nearer child first) finds
// the m-th weight, a second collects every point at least that heavy. The weights are the kernels'
// (the direct evaluation's bits); a box is skipped only when the weight at its nearest point is
// below the bar, which its points' weights cannot then reach (the rounding is monotone). False when
// the set holds over a quarter of the cloud (weights equal far out): the direct evaluation is cheaper.
bool gather_heaviest(const SpatialIndex& index, const double q[3], const kernels::WeightScale& scale,
                     std::size_t m, FastScratch& s) {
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
      kernels::inverse_quartic_weights(pts.x.subspan(nd.begin, count), pts.y.subspan(nd.begin, count),
                                       pts.z.subspan(nd.begin, count), q, scale, s.alpha);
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
  s.clear_ball();
  const std::size_t limit = index.size() / 4;
  descend(
      [&](const IndexNode& nd, std::size_t count) {
        const std::size_t first = s.ball.size;
        for (std::size_t k = 0; k < count; ++k)
          if (s.alpha[k] >= mth)
            s.ball.push_back(s.alpha[k], pts.x[nd.begin + k] - q[0], pts.y[nd.begin + k] - q[1],
                             pts.z[nd.begin + k] - q[2], static_cast<std::uint32_t>(nd.begin + k));
        s.end_run(nd.begin, first);
      },
      [&] { return s.ball.size > limit ? std::numeric_limits<double>::infinity() : mth; });
  return s.ball.size <= limit;
}

}  // namespace detail

using namespace detail;

double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h,
                            FastScratch& s) {
  if (m == 0 || m > index.size() / 4) return 0.0;
  const auto scale = kernels::weight_scale(index.nearest_squared_distance(q), h);
  if (!gather_heaviest(index, q, scale, m, s)) return 0.0;
  double d2 = 0.0;
  const FastScratch::Ball& b = s.ball;
  for (std::size_t k = 0; k < b.size; ++k)
    d2 = std::max(d2, b.dx[k] * b.dx[k] + b.dy[k] * b.dy[k] + b.dz[k] * b.dz[k]);
  return std::sqrt(d2);
}

}  // namespace lsproj
