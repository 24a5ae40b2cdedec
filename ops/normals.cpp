#include "ops/normals.hpp"

#include "engine/kdtree.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <numeric>
#include <queue>

namespace lsproj {

namespace {

Neighbours nearest_neighbours(const CloudView& cloud, const KdTree& tree, std::size_t k,
                              const RunOptions& run) {
  Neighbours g;
  const std::size_t n = cloud.size();
  g.k = std::min(k, n > 0 ? n - 1 : 0);
  g.index.resize(n * g.k);
  if (g.k == 0) return g;
  for_each_block(n, run, [&](std::size_t begin, std::size_t end) {
    std::vector<std::size_t> found(g.k + 1);
    std::vector<double> d2(g.k + 1);
    for (std::size_t i = begin; i < end; ++i) {
      const double q[3] = {cloud.x[i], cloud.y[i], cloud.z[i]};
      const std::size_t got = tree.knnSearch(q, g.k + 1, found.data(), d2.data());
      // Drop the point itself (it may not come first among exact duplicates); keep the k nearest others.
      std::size_t out = 0;
      for (std::size_t j = 0; j < got && out < g.k; ++j)
        if (found[j] != i) g.index[i * g.k + out++] = static_cast<std::uint32_t>(found[j]);
      for (; out < g.k; ++out) g.index[i * g.k + out] = g.index[i * g.k + out - 1];  // only when got <= k
    }
  });
  return g;
}

}  // namespace

Neighbours nearest_neighbours(const CloudView& cloud, std::size_t k, const RunOptions& run) {
  if (cloud.size() < 2) return {};  // no neighbours to find: k = 0
  const CloudTree t(cloud);
  return nearest_neighbours(cloud, t.tree, k, run);
}

Vec3 pca_normal(const CloudView& cloud, std::span<const std::uint32_t> points) {
  if (points.size() < 3) return Vec3::Zero();
  Vec3 mean = Vec3::Zero();
  for (auto i : points) mean += cloud.point(i);
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (auto i : points) {
    const Vec3 d = cloud.point(i) - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Vec3 n = eig.eigenvectors().col(0);  // eigenvalues ascending
  Eigen::Index big = 0;
  n.cwiseAbs().maxCoeff(&big);
  if (n[big] < 0) n = -n;
  return n.normalized();
}

std::vector<Vec3> pca_normals(const CloudView& cloud, const Neighbours& graph, const RunOptions& run) {
  std::vector<Vec3> normals(cloud.size(), Vec3::Zero());
  for_each_block(cloud.size(), run, [&](std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> set;
    for (std::size_t i = begin; i < end; ++i) {
      const auto nb = graph.of(i);
      set.assign(nb.begin(), nb.end());
      set.push_back(static_cast<std::uint32_t>(i));
      normals[i] = pca_normal(cloud, set);
    }
  });
  return normals;
}

namespace {

// The symmetric neighbourhood graph in compressed rows: j is adjacent to i when either lists the other.
struct Adjacency {
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> to;
};

Adjacency symmetric(const Neighbours& g, std::size_t n) {
  Adjacency a;
  std::vector<std::size_t> degree(n, g.k);
  for (std::size_t i = 0; i < n; ++i)
    for (auto j : g.of(i)) ++degree[j];
  a.start.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) a.start[i + 1] = a.start[i] + degree[i];
  a.to.resize(a.start[n]);
  std::vector<std::size_t> fill(a.start.begin(), a.start.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    for (auto j : g.of(i)) {
      a.to[fill[i]++] = j;
      a.to[fill[j]++] = static_cast<std::uint32_t>(i);
    }
  return a;
}

}  // namespace

void orient_mst(const CloudView& cloud, const Neighbours& graph, std::vector<Vec3>& normals,
                NormalStats* stats) {
  const std::size_t n = cloud.size();
  const Adjacency adj = symmetric(graph, n);
  std::vector<std::uint32_t> by_height(n);
  std::iota(by_height.begin(), by_height.end(), 0u);
  std::sort(by_height.begin(), by_height.end(), [&](std::uint32_t a, std::uint32_t b) {
    return cloud.z[a] > cloud.z[b] || (cloud.z[a] == cloud.z[b] && a < b);
  });
  std::vector<bool> done(n, false);
  struct Edge {
    double weight;
    std::uint32_t to, from;
    bool operator>(const Edge& o) const { return weight > o.weight || (weight == o.weight && to > o.to); }
  };
  std::priority_queue<Edge, std::vector<Edge>, std::greater<>> frontier;
  std::size_t flipped = 0, components = 0;
  auto reach = [&](std::uint32_t i) {
    done[i] = true;
    for (std::size_t e = adj.start[i]; e < adj.start[i + 1]; ++e) {
      const std::uint32_t j = adj.to[e];
      if (!done[j]) frontier.push({1.0 - std::abs(normals[i].dot(normals[j])), j, i});
    }
  };
  for (const std::uint32_t seed : by_height) {  // Prim's algorithm, one tree per connected part
    if (done[seed]) continue;
    ++components;
    if (normals[seed].z() < 0) {
      normals[seed] = -normals[seed];
      ++flipped;
    }
    reach(seed);
    while (!frontier.empty()) {
      const Edge e = frontier.top();
      frontier.pop();
      if (done[e.to]) continue;
      if (normals[e.from].dot(normals[e.to]) < 0) {
        normals[e.to] = -normals[e.to];
        ++flipped;
      }
      reach(e.to);
    }
  }
  if (stats) {
    stats->flipped = flipped;
    stats->components = components;
  }
}

std::vector<Vec3> estimate_normals(const CloudView& cloud, const EngineParams& params,
                                   const NormalOptions& options, const RunOptions& run,
                                   const SpatialIndex* index, NormalStats* stats, FastCounters* counters) {
  const std::size_t n = cloud.size();
  if (n == 0) return {};
  // Without the normal weights: where the normal turns with the curvature they shrink the set, and
  // the fitted normal's error grew with them (torus at 0.5 spacings: 1.82 degrees against 0.59,
  // docs/fit.md).
  EngineParams unweighted = params;
  unweighted.tuning.normal_bandwidth = 0.0;
  const auto projections = project_queries(cloud, cloud, unweighted, std::nullopt, run, index, counters);
  const CloudTree t(cloud);  // one tree for the neighbourhood graph and the working sets
  const Neighbours graph = nearest_neighbours(cloud, t.tree, options.neighbours, run);
  std::vector<Vec3> normals(n, Vec3::Zero());
  std::vector<std::uint8_t> from_pca(n, 0);
  // The final working set is a ball around p (spec §4): its |S| nearest points, p among them. A
  // PCA needs a few: sets smaller than the graph's k (or over 4096 points) are replaced by p and its
  // k neighbours.
  for_each_block(n, run, [&](std::size_t begin, std::size_t end) {
    std::vector<std::size_t> found;
    std::vector<double> d2;
    std::vector<std::uint32_t> set;
    for (std::size_t i = begin; i < end; ++i) {
      const Projection& p = projections[i];
      if (options.method == NormalMethod::fit && p.surface != FittedSurface::mean) {
        normals[i] = p.direction;  // the fitted surface's unit normal at p*
        from_pca[i] = 2;
        continue;
      }
      if (options.method == NormalMethod::projection && p.direction.squaredNorm() > 0) {
        normals[i] = p.direction;  // unit m = p* - p
        continue;
      }
      from_pca[i] = 1;
      const std::size_t k = static_cast<std::size_t>(p.support);
      if (k <= graph.k + 1 || k > 4096) {
        const auto nb = graph.of(i);
        set.assign(nb.begin(), nb.end());
        set.push_back(static_cast<std::uint32_t>(i));
      } else {
        found.resize(k);
        d2.resize(k);
        const double q[3] = {cloud.x[i], cloud.y[i], cloud.z[i]};
        const std::size_t got = t.tree.knnSearch(q, k, found.data(), d2.data());
        set.assign(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(got));
      }
      normals[i] = pca_normal(cloud, set);
    }
  });
  NormalStats local;
  local.from_pca = static_cast<std::size_t>(std::count(from_pca.begin(), from_pca.end(), 1));
  local.from_fit = static_cast<std::size_t>(std::count(from_pca.begin(), from_pca.end(), 2));
  local.from_projection = n - local.from_pca - local.from_fit;
  if (options.orient == Orientation::mst) orient_mst(cloud, graph, normals, &local);
  if (stats) *stats = local;
  return normals;
}

}  // namespace lsproj
