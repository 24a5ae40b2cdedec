#include "engine/s2_ball.hpp"

#include "engine/bound_math.hpp"

#include <algorithm>
#include <array>
#include <functional>
#include <utility>

namespace lsproj {
namespace detail {

void sort_by_index(FastScratch& s) {
  // Keys (index << 32 | position) sorted a byte of the index at a time, skipping the bytes every
  // index shares; then the entries gathered in that order.
  std::vector<FastScratch::Candidate>& ball = s.ball;
  const std::size_t n = ball.size();
  if (n < 2) return;
  std::vector<std::uint64_t>& keys = s.keys;
  std::vector<std::uint64_t>& spare = s.keys_spare;
  keys.resize(n);
  spare.resize(n);
  std::array<std::array<std::uint32_t, 256>, 4> start{};
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = ball[k].index;
    keys[k] = std::uint64_t{i} << 32 | k;
    for (int d = 0; d < 4; ++d) ++start[d][(i >> (8 * d)) & 255];
  }
  bool moved = false;
  for (int d = 0; d < 4; ++d) {
    auto& slot = start[d];
    const int shift = 32 + 8 * d;
    if (slot[(keys[0] >> shift) & 255] == n) continue;
    std::uint32_t total = 0;
    for (auto& c : slot) total += std::exchange(c, total);
    for (const std::uint64_t key : keys) spare[slot[(key >> shift) & 255]++] = key;
    keys.swap(spare);
    moved = true;
  }
  if (!moved) return;
  s.ball_spare.resize(n);
  for (std::size_t k = 0; k < n; ++k) s.ball_spare[k] = ball[keys[k] & 0xffffffffu];
  ball.swap(s.ball_spare);
}

kernels::Moments ball_moments(const FastScratch& s, std::size_t n) {
  kernels::Moments m;
  for (std::size_t k = 0; k < n; ++k) {
    const auto& c = s.ball[k];
    m.c0 += c.alpha;
    m.cx += c.alpha * c.dx;
    m.cy += c.alpha * c.dy;
    m.cz += c.alpha * c.dz;
    m.alpha_max = std::max(m.alpha_max, c.alpha);
  }
  return m;
}

std::size_t count_at_least(const FastScratch& s, std::size_t n, double limit) {
  std::size_t kept = 0;
  for (std::size_t k = 0; k < n; ++k) kept += s.ball[k].alpha >= limit;
  return kept;
}

void keep_at_least(FastScratch& s, std::size_t n, double limit) {
  std::size_t kept = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (s.ball[k].alpha >= limit) s.ball[kept++] = s.ball[k];
}

FitSet fit_set(FastScratch& s, std::size_t n) {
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
