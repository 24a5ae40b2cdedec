#include "engine/point_normals.hpp"

#include "engine/index.hpp"
#include "engine/index_build.hpp"
#include "kernels/fit_sums.hpp"

#include <tbb/parallel_for.h>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <thread>
#include <utility>
#include <vector>

namespace lsproj {
namespace {

// Middle over largest eigenvalue below which the points lie on a line: no normal (the closed-form
// eigenvalues of a line's scatter are zero only within about 1e-10 of the largest).
constexpr double kLine = 1e-6;

// The smallest principal axis of the weighted points the sums hold; zero where undetermined.
Vec3 normal_of(const kernels::BallScatter& b) {
  if (b.count < static_cast<double>(kMinNormalPoints) || !(b.w > 0.0)) return Vec3::Zero();
  const Vec3 m = Vec3(b.s[0], b.s[1], b.s[2]) / b.w;
  Eigen::Matrix3d c;
  c << b.ss[0], b.ss[1], b.ss[2], b.ss[1], b.ss[3], b.ss[4], b.ss[2], b.ss[4], b.ss[5];
  c = c / b.w - m * m.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(c);  // closed form: a weight's normal needs no more
  const Vec3 lambda = eig.eigenvalues();
  if (!(lambda[2] > 0.0) || !(lambda[1] > kLine * lambda[2])) return Vec3::Zero();
  const Vec3 v = eig.eigenvectors().col(0);
  return v.allFinite() ? v : Vec3::Zero();
}

// The leaves whose boxes come within `radius` of leaf `leaf`'s box, in the index's order.
void leaves_near(const LeafNormals::Tree& index, std::size_t leaf, double r2,
                 std::vector<std::uint32_t>& stack, std::vector<std::uint32_t>& out) {
  const auto& nodes = index.nodes;
  const Vec3 lo(nodes[leaf].lo[0], nodes[leaf].lo[1], nodes[leaf].lo[2]);
  const Vec3 hi(nodes[leaf].hi[0], nodes[leaf].hi[1], nodes[leaf].hi[2]);
  out.clear();
  stack.assign(1, 0);
  while (!stack.empty()) {
    const std::uint32_t i = stack.back();
    stack.pop_back();
    const IndexNode& nd = nodes[i];
    if (nd.end == nd.begin || box_to_box_squared_distance(nd, lo, hi) > r2) continue;
    if (i >= index.first_leaf) {
      out.push_back(i);
      continue;
    }
    stack.push_back(2 * i + 2);  // the left child first: its range precedes
    stack.push_back(2 * i + 1);
  }
}

// The points within r of a leaf's box, sorted along the box's longest axis (ties by position, so
// the order is a function of the points), so that each point of the leaf reads only the slab
// within r of it along that axis.
struct Candidates {
  int axis = 0;
  std::vector<std::pair<double, std::uint32_t>> keyed;
  std::vector<double> x, y, z;
  void gather(const LeafNormals::Tree& index, const IndexNode& leaf, const std::vector<std::uint32_t>& near,
              double r2) {
    const CloudView& p = index.points;
    axis = 0;
    for (int k = 1; k < 3; ++k)
      if (leaf.hi[k] - leaf.lo[k] > leaf.hi[axis] - leaf.lo[axis]) axis = k;
    keyed.clear();
    for (const std::uint32_t j : near)
      for (std::uint32_t k = index.nodes[j].begin; k < index.nodes[j].end; ++k) {
        const double q[3] = {p.x[k], p.y[k], p.z[k]};
        if (box_min_squared_distance(leaf, q) <= r2) keyed.emplace_back(q[axis], k);
      }
    std::sort(keyed.begin(), keyed.end());
    x.resize(keyed.size());
    y.resize(keyed.size());
    z.resize(keyed.size());
    for (std::size_t k = 0; k < keyed.size(); ++k) {
      x[k] = p.x[keyed[k].second];
      y[k] = p.y[keyed[k].second];
      z[k] = p.z[keyed[k].second];
    }
  }
  Vec3 normal_at(const double pi[3], double r) const {
    const std::vector<double>& key = axis == 0 ? x : axis == 1 ? y : z;
    const auto lo = std::lower_bound(key.begin(), key.end(), pi[axis] - r) - key.begin();
    const auto hi = std::upper_bound(key.begin(), key.end(), pi[axis] + r) - key.begin();
    const auto slab = [&](const std::vector<double>& c) {
      return std::span<const double>(c.data() + lo, static_cast<std::size_t>(hi - lo));
    };
    return normal_of(kernels::ball_scatter(slab(x), slab(y), slab(z), pi, r));
  }
};

}  // namespace

void PointNormals::ensure(std::span<const std::uint32_t> at) const {
  if (leaves) leaves->ensure(at);
}

void PointNormals::ensure_all() const {
  if (leaves) leaves->ensure_all();
}

LeafNormals::LeafNormals(const SpatialIndex& index, double radius, std::span<float> x, std::span<float> y,
                         std::span<float> z)
    : index_{index.nodes(), index.first_leaf(), index.points()},
      radius_(radius),
      x_(x),
      y_(y),
      z_(z),
      state_(std::make_unique<std::atomic<std::uint8_t>[]>(index.nodes().size() - index.first_leaf())) {}

LeafNormals::Leaf LeafNormals::leaf_of(std::uint32_t k) const {
  // Down the splits from the root's range, reading no node; without branches, since the side is as
  // often one as the other.
  Leaf l{0, 0, index_.nodes[0].end};
  while (l.node < index_.first_leaf) {
    const std::uint32_t mid = detail::split_position(l.begin, l.end);
    const bool left = k < mid;
    l.node = 2 * l.node + 2 - static_cast<std::size_t>(left);
    l.end = left ? mid : l.end;
    l.begin = left ? l.begin : mid;
  }
  return l;
}

void LeafNormals::ensure(std::span<const std::uint32_t> at) const {
  for (auto k = at.begin(); k != at.end();) {
    const Leaf l = leaf_of(*k);
    ensure_leaf(l.node - index_.first_leaf);
    k = std::lower_bound(k + 1, at.end(), l.end);  // positions ascend: the leaf's run skipped at once
  }
}

void LeafNormals::ensure_all() const {
  tbb::parallel_for(std::size_t{0}, index_.nodes.size() - index_.first_leaf,
                    [&](std::size_t leaf) { ensure_leaf(leaf); });
}

void LeafNormals::ensure_leaf(std::size_t leaf) const {
  std::atomic<std::uint8_t>& s = state_[leaf];
  if (s.load(std::memory_order_acquire) == 2) return;
  std::uint8_t todo = 0;
  if (s.compare_exchange_strong(todo, 1, std::memory_order_acq_rel)) {
    compute_leaf(leaf);
    s.store(2, std::memory_order_release);
    return;
  }
  while (s.load(std::memory_order_acquire) != 2) std::this_thread::yield();  // another thread has it
}

void LeafNormals::compute_leaf(std::size_t leaf) const {
  thread_local std::vector<std::uint32_t> stack, near;
  thread_local Candidates c;
  const std::size_t node = index_.first_leaf + leaf;
  const IndexNode& nl = index_.nodes[node];
  if (nl.end == nl.begin) return;
  const CloudView& p = index_.points;
  leaves_near(index_, node, radius_ * radius_, stack, near);
  c.gather(index_, nl, near, radius_ * radius_);
  for (std::uint32_t i = nl.begin; i < nl.end; ++i) {
    const double pi[3] = {p.x[i], p.y[i], p.z[i]};
    const Vec3 n = c.normal_at(pi, radius_);
    x_[i] = static_cast<float>(n.x());
    y_[i] = static_cast<float>(n.y());
    z_[i] = static_cast<float>(n.z());
  }
}

}  // namespace lsproj
