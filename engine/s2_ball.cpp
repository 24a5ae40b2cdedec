#include "engine/s2_ball.hpp"

#include "engine/bound_math.hpp"

#include <algorithm>
#include <functional>

namespace lsproj {
namespace detail {

kernels::Moments prefix_moments(const FastScratch& s, std::size_t n) {
  return {s.c0[n], s.cx[n], s.cy[n], s.cz[n], s.ball[0].alpha};
}

std::size_t kept_prefix(const FastScratch& s, std::size_t n, double limit) {
  const auto end = s.ball.begin() + static_cast<std::ptrdiff_t>(n);
  return static_cast<std::size_t>(
      std::partition_point(s.ball.begin(), end, [limit](const auto& c) { return c.alpha >= limit; }) -
      s.ball.begin());
}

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
  return {std::span<const double>(s.fit_dx), std::span<const double>(s.fit_dy),
          std::span<const double>(s.fit_dz), std::span<const double>(s.fit_alpha)};
}

void sort_ball(FastScratch& s, std::size_t kept) {
  const auto heavier = [](const auto& a, const auto& b) {
    return a.alpha > b.alpha || (a.alpha == b.alpha && a.index < b.index);
  };
  if (kept < s.ball.size()) {  // the ball's edge beyond S2 needs no order
    std::nth_element(s.ball.begin(), s.ball.begin() + static_cast<std::ptrdiff_t>(kept), s.ball.end(),
                     heavier);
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
  s.ball.clear();
  const std::size_t limit = index.size() / 4;
  descend(
      [&](const IndexNode& nd, std::size_t count) {
        const std::uint32_t* order = index.order().data() + nd.begin;
        for (std::size_t k = 0; k < count; ++k)
          if (s.alpha[k] >= mth)
            s.ball.push_back({s.alpha[k], pts.x[nd.begin + k] - q[0], pts.y[nd.begin + k] - q[1],
                              pts.z[nd.begin + k] - q[2], order[k]});
      },
      [&] { return s.ball.size() > limit ? std::numeric_limits<double>::infinity() : mth; });
  return s.ball.size() <= limit;
}

}  // namespace detail

using namespace detail;

double mth_nearest_distance(const SpatialIndex& index, const double q[3], std::size_t m, double h,
                            FastScratch& s) {
  if (m == 0 || m > index.size() / 4) return 0.0;
  const auto scale = kernels::weight_scale(index.nearest_squared_distance(q), h);
  if (!gather_heaviest(index, q, scale, m, s)) return 0.0;
  double d2 = 0.0;
  for (const auto& c : s.ball) d2 = std::max(d2, c.dx * c.dx + c.dy * c.dy + c.dz * c.dz);
  return std::sqrt(d2);
}

}  // namespace lsproj
