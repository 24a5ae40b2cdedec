// The certified fast path against the direct evaluation (the oracle): equal passes, support and
// stop reason for every query, coordinates within 1e-12 of the bounding-box diagonal.
#include "engine/auto_params.hpp"
#include "engine/fast_path/fast_lsp.hpp"
#include "engine/index.hpp"
#include "engine/params.hpp"
#include "engine/scheduler.hpp"
#include "engine/spacing.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

using namespace lsproj;

namespace {

struct Comparison {
  std::size_t queries = 0, mismatches = 0;
  FastCounters counters;
};

// Runs both paths over the queries and counts every query whose result differs.
Comparison compare(const Cloud& cloud, const Cloud& queries, const EngineParams& prm,
                   const std::optional<Vec3>& dir = std::nullopt) {
  RunOptions exact;
  exact.exact = true;
  RunOptions fast;
  fast.block_size = 17;
  Comparison c;
  const auto a = project_queries(cloud.view(), queries.view(), prm, dir, exact);
  const auto b = project_queries(cloud.view(), queries.view(), prm, dir, fast, nullptr, &c.counters);
  // The bounding box of cloud and queries together: p* = q + m cancels digits of a far query's q.
  Cloud both = cloud;
  both.append(queries);
  const double tol = 1e-12 * std::max(both.bounds().diagonal(), 1e-300);
  for (std::size_t i = 0; i < a.size(); ++i) {
    ++c.queries;
    const bool same = a[i].iterations == b[i].iterations && a[i].support == b[i].support &&
                      a[i].stop == b[i].stop && (a[i].point - b[i].point).norm() <= tol &&
                      std::abs(a[i].t - b[i].t) <= tol &&
                      // n = m / |m| is undefined where m vanishes within rounding (a set symmetric about q)
                      (std::max(a[i].t, b[i].t) <= tol || (a[i].direction - b[i].direction).norm() <= 1e-9);
    if (!same) {
      ++c.mismatches;
      if (c.mismatches <= 3)
        MESSAGE("query " << i << ": direct K=" << a[i].iterations << " |S|=" << a[i].support << " stop="
                         << int(a[i].stop) << "  fast K=" << b[i].iterations << " |S|=" << b[i].support
                         << " stop=" << int(b[i].stop) << " dp=" << (a[i].point - b[i].point).norm()
                         << " dt=" << std::abs(a[i].t - b[i].t));
    }
  }
  return c;
}

Cloud every_kth(const Cloud& c, std::size_t k) {
  Cloud q;
  for (std::size_t i = 0; i < c.size(); i += k) q.push_point(c.x[i], c.y[i], c.z[i]);
  return q;
}

EngineParams with_defaults(const Cloud& c) {
  return resolve(Params{}, estimate_spacing(c.view()));
}

// Adversarial shapes for the far-field bounds: a noisy surface of n points, a strongly anisotropic
// copy, a copy at a georeferenced offset, and one with `extra` duplicates of its first `distinct` points.
std::vector<Cloud> adversarial_clouds(std::size_t n, std::uint64_t seed, std::size_t extra,
                                      std::size_t distinct) {
  const Cloud wave = noisy_wave(n, 0.1, 0.004, seed);
  Cloud stretched = wave, shifted = wave, dups = wave;
  for (std::size_t i = 0; i < wave.size(); ++i) {
    stretched.x[i] *= 1000.0;
    stretched.z[i] *= 0.01;
    shifted.x[i] += 5e5;
    shifted.y[i] += 5e6;
  }
  for (std::size_t i = 0; i < extra; ++i)
    dups.push_point(wave.x[i % distinct], wave.y[i % distinct], wave.z[i % distinct]);
  return {wave, stretched, shifted, dups};
}

}  // namespace

TEST_CASE("index: leaf order is a permutation, nodes bound their points, nearest is exact") {
  const Cloud c = noisy_sphere(5000, 2.0, 0.05, 3);
  const SpatialIndex index(c.view(), 16);
  std::vector<bool> seen(c.size(), false);
  for (auto i : index.order()) seen[i] = true;
  CHECK(std::all_of(seen.begin(), seen.end(), [](bool b) { return b; }));
  for (std::size_t n = 0; n < index.nodes().size(); ++n) {
    const auto& nd = index.nodes()[n];
    if (index.is_leaf(n)) CHECK(nd.end - nd.begin <= 16);
    for (std::uint32_t k = nd.begin; k < nd.end; ++k)
      for (int a = 0; a < 3; ++a) {
        const double v = a == 0 ? index.points().x[k] : a == 1 ? index.points().y[k] : index.points().z[k];
        REQUIRE(v >= nd.lo[a]);
        REQUIRE(v <= nd.hi[a]);
      }
  }
  Random rng(4);
  for (int k = 0; k < 50; ++k) {
    const double q[3] = {rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3)};
    double best = 1e300;
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double dx = c.x[i] - q[0], dy = c.y[i] - q[1], dz = c.z[i] - q[2];
      best = std::min(best, dx * dx + dy * dy + dz * dz);
    }
    CHECK(index.nearest_squared_distance(q) == best);
  }
}

TEST_CASE("fast path = direct: thinning noisy surfaces with the defaults and the paper preset") {
  for (const auto& cloud : {noisy_sphere(6000, 1.0, 0.01, 1), noisy_wave(6000, 0.1, 0.004, 2)}) {
    const auto queries = every_kth(cloud, 3);
    for (const auto& prm : {with_defaults(cloud), resolve(Params::paper(), 0.0)}) {
      const auto c = compare(cloud, queries, prm);
      CHECK(c.mismatches == 0);
      CHECK(c.counters.queries == queries.size());
      MESSAGE("h=" << prm.h << ": " << c.counters.fallbacks << " fallbacks, " << c.counters.tightened
                   << " exact pass 1, " << c.counters.certified_decisions << " certified decisions");
    }
  }
}

TEST_CASE("fast path = direct: duplicates, ties, queries on cloud points and far away") {
  Random rng(7);
  Cloud c;
  for (int i = 0; i < 1500; ++i)
    c.push_point(std::floor(rng.uniform(0, 30)) * 0.1, std::floor(rng.uniform(0, 30)) * 0.1,
                 0.0);  // many exact duplicates on a grid
  const Cloud grid = test::grid_plane(25);
  c.append(grid);
  Cloud q = every_kth(c, 5);
  for (int i = 0; i < 100; ++i) q.push_point(rng.uniform(-5, 8), rng.uniform(-5, 8), rng.uniform(-3, 3));
  for (double far : {50.0, 1e4, 1e8}) q.push_point(far, -far, far);
  Params p;
  for (const auto& prm : {with_defaults(c), resolve(Params::paper(), 0.0), resolve(p, 0.05)}) {
    const auto cmp = compare(c, q, prm);
    CHECK(cmp.mismatches == 0);
  }
}

TEST_CASE("fast path = direct: anisotropic, tiny and huge coordinates, georeferenced offsets") {
  const Cloud base = noisy_wave(3000, 0.1, 0.003, 5);
  struct Variant {
    const char* name;
    Vec3 scale, offset;
  };
  for (const Variant v : {Variant{"anisotropic", Vec3(1000, 1, 0.01), Vec3::Zero()},
                          Variant{"tiny", Vec3::Constant(1e-9), Vec3::Zero()},
                          Variant{"huge", Vec3::Constant(1e9), Vec3::Zero()},
                          Variant{"offset", Vec3::Ones(), Vec3(5e5, 5e6, 300)}}) {
    CAPTURE(v.name);
    Cloud c = base;
    for (std::size_t i = 0; i < c.size(); ++i) {
      c.x[i] = c.x[i] * v.scale.x() + v.offset.x();
      c.y[i] = c.y[i] * v.scale.y() + v.offset.y();
      c.z[i] = c.z[i] * v.scale.z() + v.offset.z();
    }
    const auto q = every_kth(c, 4);
    CHECK(compare(c, q, with_defaults(c)).mismatches == 0);
  }
}

TEST_CASE("fast path = direct: off-cloud queries, DP, min-support and pass limits") {
  const Cloud c = noisy_sphere(4000, 1.0, 0.01, 9);
  Random rng(10);
  Cloud q;
  for (int i = 0; i < 400; ++i) {
    const Vec3 d = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized() * rng.uniform(0.7, 1.5);
    q.push_point(d.x(), d.y(), d.z());
  }
  auto prm = with_defaults(c);
  CHECK(compare(c, q, prm).mismatches == 0);
  CHECK(compare(c, q, prm, Vec3(0.3, -0.2, 1.0)).mismatches == 0);
  auto with_eps = prm;  // eps > 0: pass 1 starts from shared block plans
  with_eps.eps = 1e-4;
  CHECK(compare(c, q, with_eps).mismatches == 0);
  CHECK(compare(c, q, with_eps, Vec3(0.3, -0.2, 1.0)).mismatches == 0);
  for (std::size_t m : {0u, 4u, 64u}) {
    auto p = prm;
    p.min_support = m;
    CHECK(compare(c, q, p).mismatches == 0);
  }
  for (int k : {1, 2, 3}) {
    auto p = prm;
    p.max_iters = k;
    CHECK(compare(c, q, p).mismatches == 0);
  }
}

TEST_CASE("fast path = direct: the paper preset on a millimetre scan, where blocks use local expansions") {
  // 20,000 points over 140 x 140 mm: h = 1 mm is small against the scan, so far fields are expanded.
  Cloud c = noisy_wave(20000, 0.1, 0.0012, 31);
  for (auto* col : {&c.x, &c.y, &c.z})
    for (auto& v : *col) v *= 140.0;
  const EngineParams prm = resolve(Params::paper(), 0.0);
  Cloud on = every_kth(c, 23), off = on, dp = on;
  for (std::size_t i = 0; i < off.size(); ++i) off.z[i] += (i % 3 + 1) * 1.5;  // beyond h: scaled weights
  const auto thin = compare(c, on, prm), lifted = compare(c, off, prm),
             directed = compare(c, dp, prm, Vec3(0.1, 0.2, 1.0));
  CHECK(thin.mismatches == 0);
  CHECK(lifted.mismatches == 0);
  CHECK(directed.mismatches == 0);
  for (const auto* r : {&thin, &lifted, &directed}) CHECK(r->counters.expansions > r->queries / 2);
  MESSAGE(thin.counters.expansions << "/" << thin.queries << " thinning queries took the block expansion, "
                                   << lifted.counters.expansions << "/" << lifted.queries << " lifted ones");
}

TEST_CASE("randomised: fast path = direct over many small clouds and parameters") {
  Random rng(2024);
  std::size_t total = 0, mismatches = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t n = 50 + static_cast<std::size_t>(rng.uniform() * 3000);
    Cloud c = trial % 2 ? noisy_sphere(n, rng.uniform(0.1, 10), rng.uniform(0, 0.05), trial)
                        : noisy_wave(n, 0.1, rng.uniform(0, 0.01), trial);
    for (int d = 0; d < 5; ++d) c.push_point(c.x[d], c.y[d], c.z[d]);
    Cloud q = every_kth(c, 7);
    for (int i = 0; i < 20; ++i) q.push_point(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    EngineParams p = with_defaults(c);
    p.h *= rng.uniform(0.3, 3.0);
    p.eps = p.h * std::pow(10.0, rng.uniform(-8, -2));
    p.min_support = static_cast<std::size_t>(rng.uniform() * 40);
    p.max_iters = 1 + static_cast<int>(rng.uniform() * 30);
    const auto cmp = compare(c, q, p);
    total += cmp.queries;
    mismatches += cmp.mismatches;
  }
  MESSAGE(total << " queries compared");
  CHECK(mismatches == 0);
}

TEST_CASE("far-node bounds hold the exact sums (first and third order, every node beyond the ball)") {
  Random rng(13);
  std::size_t checked = 0, tighter = 0;
  const auto clouds = adversarial_clouds(4000, 12, 500, 7);
  for (const Cloud* c : {&clouds[0], &clouds[1], &clouds[2], &clouds[3]}) {
    const SpatialIndex index(c->view(), 8);
    const CloudView pts = index.points();
    const double spacing = estimate_spacing(c->view());
    for (int k = 0; k < 12; ++k) {
      const std::size_t at = static_cast<std::size_t>(rng.uniform() * static_cast<double>(c->size()));
      const double lift = k % 3 == 0 ? 0.0 : rng.uniform(-20, 20) * spacing;
      const double q[3] = {c->x[at], c->y[at], c->z[at] + lift};
      const double h = spacing * rng.uniform(0.5, 8.0);
      const double d2_min = index.nearest_squared_distance(q);
      const auto scale = kernels::weight_scale(d2_min, h);
      const double r2 = gathered_ball_squared_radius(d2_min, scale);
      for (std::uint32_t i = 0; i < index.nodes().size(); ++i) {
        const IndexNode& nd = index.nodes()[i];
        const double dmin2 = box_min_squared_distance(nd, q);
        if (nd.end == nd.begin || dmin2 <= r2) continue;
        const FarFieldBounds f = bound_far_node(index, i, q, scale);
        double c0 = 0.0, cs[3] = {0.0, 0.0, 0.0};
        test::add_direct_sums(pts, nd.begin, nd.end, q, scale, c0, cs);
        ++checked;
        const double cnt = static_cast<double>(nd.end - nd.begin);
        const double slack = 1e-13 * cnt;  // the brute-force sums' own rounding
        REQUIRE(c0 >= f.c0_lo - slack * c0);
        REQUIRE(c0 <= f.c0_hi + slack * c0);
        const double magnitude = std::max({f.magnitude[0], f.magnitude[1], f.magnitude[2]});
        REQUIRE(test::outside_box(cs, f.c.mid, f.c.box) <= f.c.ball + slack * magnitude);
        // The third order must be doing something: narrower than the first-order box alone.
        auto alpha = [&](double d2) {
          const double u = d2 * scale.inv_r2;
          return 1.0 / (scale.bias + u * u);
        };
        const double w = cnt * (alpha(dmin2) - alpha(box_max_squared_distance(nd, q)));
        tighter += (f.c0_hi - f.c0_lo) < 0.5 * w;
      }
    }
  }
  MESSAGE(checked << " far nodes checked, " << tighter << " with c0 bounds under half the first-order width");
  CHECK(checked > 1000);
  CHECK(tighter > checked / 10);
}

TEST_CASE("single-precision leaves hold the exact sums within their bound, at every scale and offset") {
  Random rng(29);
  std::size_t checked = 0, leaves = 0, refused = 0, within_ball = 0;
  double worst_c0 = 0.0, worst_c = 0.0, widest = 0.0;  // error / bound, and the bound relative to c0
  auto clouds = adversarial_clouds(3000, 31, 400, 5);
  for (const double factor : {1e-9, 1e9}) {
    Cloud c = clouds[0];
    for (std::size_t i = 0; i < c.size(); ++i) {
      c.x[i] *= factor;
      c.y[i] *= factor;
      c.z[i] *= factor;
    }
    clouds.push_back(c);
  }
  for (const std::size_t leaf_size : {8, 128}) {
    for (const Cloud& c : clouds) {
      const SpatialIndex index(c.view(), leaf_size);
      const SinglePoints single = index.single();
      REQUIRE(single.available);
      REQUIRE(single.stride % kernels::kSingleLanes == 0);
      const CloudView pts = index.points();
      const double spacing = estimate_spacing(c.view());
      std::vector<kernels::SingleLeaf> pending;
      std::vector<std::uint32_t> held, others;
      for (int k = 0; k < 10; ++k) {
        const std::size_t at = static_cast<std::size_t>(rng.uniform() * static_cast<double>(c.size()));
        // On the cloud and off it; every third query with h so small that its weights' bias
        // (h / d_min)^4 leaves float's range: refused.
        const double lift = k % 3 == 0 ? 0.0 : rng.uniform(-20, 20) * spacing;
        const double q[3] = {c.x[at], c.y[at], c.z[at] + lift};
        const double h = spacing * (k % 3 == 2 ? 1e-9 : rng.uniform(0.5, 8.0));
        const double d2_min = index.nearest_squared_distance(q);
        const auto scale = kernels::weight_scale(d2_min, h);
        const double r2 = gathered_ball_squared_radius(d2_min, scale);
        SingleLeaves single_leaves(index, q, scale, r2, pending, held);
        std::size_t offered = 0;
        for (std::uint32_t i = static_cast<std::uint32_t>(index.first_leaf()); i < index.nodes().size();
             ++i) {
          const IndexNode& nd = index.nodes()[i];
          if (nd.end == nd.begin || rng.uniform() < 0.5) continue;
          // Leaves reaching into the ball too: the kernel must leave them to double.
          if (!single_leaves.add(i)) {
            ++refused;
            continue;
          }
          ++offered;
        }
        if (single_leaves.pending() == 0) continue;
        const SingleSums sums = single_leaves.take(others);
        REQUIRE(single_leaves.pending() == 0);
        REQUIRE(held.size() + others.size() == offered);
        REQUIRE(sums.leaves == held.size());
        for (const std::uint32_t i : others) {
          const IndexNode& nd = index.nodes()[i];
          within_ball += box_min_squared_distance(nd, q) <= r2;
        }
        double c0 = 0.0, cs[3] = {0.0, 0.0, 0.0}, count = 0.0;
        for (const std::uint32_t i : held) {
          const IndexNode& nd = index.nodes()[i];
          REQUIRE(box_min_squared_distance(nd, q) > r2);
          test::add_direct_sums(pts, nd.begin, nd.end, q, scale, c0, cs);
          count += static_cast<double>(nd.end - nd.begin);
          ++leaves;
        }
        if (held.empty()) continue;
        ++checked;
        const double slack = 1e-13 * count;  // the brute-force sums' own rounding
        REQUIRE(std::abs(c0 - sums.c0) <= sums.c0_error + slack * c0);
        worst_c0 = std::max(worst_c0, std::abs(c0 - sums.c0) / sums.c0_error);
        widest = std::max(widest, sums.c0_error / sums.c0);
        for (int a = 0; a < 3; ++a) {
          CAPTURE(a);
          REQUIRE(std::abs(cs[a] - sums.c[a]) <= sums.c_error[a] + slack * sums.magnitude[a]);
          REQUIRE(sums.magnitude[a] >= std::abs(cs[a]));
          worst_c = std::max(worst_c, std::abs(cs[a] - sums.c[a]) / sums.c_error[a]);
        }
      }
    }
  }
  MESSAGE(checked << " queries, " << leaves << " leaves in single precision (" << refused << " refused, "
                  << within_ball << " left to double within the ball); error / bound at most " << worst_c0
                  << " (c0), " << worst_c << " (c); bound / c0 at most " << widest);
  CHECK(checked > 80);
  CHECK(refused > 0);      // the far queries' scales are refused
  CHECK(within_ball > 0);  // leaves reaching into the ball come back
  CHECK(widest < 1e-4);    // tight enough to decide on (with up to ~1000 leaves in one sum here)
  CHECK(worst_c0 > 1e-3);  // and not absurdly loose
}

TEST_CASE("the index's single-precision points: leaf offsets from the anchor, scaled, padded") {
  const Cloud c = adversarial_clouds(2000, 41, 300, 3)[2];  // georeferenced: offsets of 5e5 and 5e6
  const SpatialIndex index(c.view(), 100);
  const SinglePoints s = index.single();
  REQUIRE(s.available);
  std::size_t widest = 0;
  for (std::size_t i = index.first_leaf(); i < index.nodes().size(); ++i)
    widest = std::max<std::size_t>(widest, index.nodes()[i].end - index.nodes()[i].begin);
  CHECK(s.stride == (widest + 15) / 16 * 16);
  CHECK(std::ilogb(s.scale) == std::ilogb(1.0 / s.scale) * -1);  // a power of two
  const CloudView pts = index.points();
  double largest = 0.0;
  for (std::size_t l = 0; l + index.first_leaf() < index.nodes().size(); ++l) {
    const IndexNode& nd = index.nodes()[index.first_leaf() + l];
    for (std::size_t k = 0; k < s.stride; ++k) {
      const std::size_t e = s.leaves[l].begin + k;
      if (k >= nd.end - nd.begin) {
        CHECK((s.x[e] == kernels::kSinglePad && s.y[e] == kernels::kSinglePad &&
               s.z[e] == kernels::kSinglePad));
        continue;
      }
      const double p[3] = {pts.x[nd.begin + k], pts.y[nd.begin + k], pts.z[nd.begin + k]},
                   f[3] = {s.x[e], s.y[e], s.z[e]};
      double d2 = 0.0;
      const kernels::SingleLeaf& leaf = s.leaves[l];
      for (int a = 0; a < 3; ++a) {
        const double offset = p[a] - leaf.anchor[a];
        CHECK(std::abs(f[a] / s.scale - offset) <= 0x1p-24 * std::abs(offset) * 1.0001);
        d2 += offset * offset;
      }
      CHECK(d2 <= leaf.extent2);
    }
    const kernels::SingleLeaf& leaf = s.leaves[l];
    CHECK(leaf.node == index.first_leaf() + l);
    CHECK(leaf.begin == l * s.stride);
    for (int a = 0; a < 3; ++a) CHECK((leaf.lo[a] == nd.lo[a] && leaf.hi[a] == nd.hi[a]));
    largest = std::max(largest, std::sqrt(leaf.extent2) * s.scale);
  }
  CHECK(largest >= 0.5);
  CHECK(largest < 1.0);
}

TEST_CASE(
    "t_1's interval holds |c| / c0 and (c . n) / c0 for every c of a box plus a ball, and reaches its "
    "extremes") {
  Random rng(41);
  std::size_t checked = 0;
  for (int k = 0; k < 300; ++k) {
    MomentSet set;
    const double scale = k % 3 == 0 ? 0.05 : 1.0;  // a third of the sets hold the origin or come near it
    for (int a = 0; a < 3; ++a) {
      set.mid[a] = rng.uniform(-1, 1) * scale;
      set.box[a] = rng.uniform(0, 0.2);
    }
    set.ball = k % 5 == 0 ? 0.0 : rng.uniform(0, 0.3);
    const double c0_lo = rng.uniform(0.5, 2.0), c0_hi = c0_lo * (1 + rng.uniform(0, 0.1));
    Vec3 n(rng.normal(), rng.normal(), rng.normal());
    n.normalize();
    const auto [lsp_lo, lsp_hi] = t1_interval(set, c0_lo, c0_hi, nullptr);
    const auto [dp_lo, dp_hi] = t1_interval(set, c0_lo, c0_hi, &n);
    auto check = [&](const Vec3& c, double c0) {
      CHECK(c.norm() / c0 >= lsp_lo);
      CHECK(c.norm() / c0 <= lsp_hi);
      CHECK(c.dot(n) / c0 >= dp_lo);
      CHECK(c.dot(n) / c0 <= dp_hi);
      ++checked;
    };
    for (int j = 0; j < 200; ++j) {  // box corners and random points, on the ball's surface or inside
      Vec3 c, v(rng.normal(), rng.normal(), rng.normal());
      v *= (j % 2 ? 1.0 : rng.uniform()) * set.ball / v.norm();
      for (int a = 0; a < 3; ++a)
        c[a] = set.mid[a] + (j < 8 ? ((j >> a) & 1 ? 1.0 : -1.0) : rng.uniform(-1, 1)) * set.box[a];
      check(c + v, j % 3 == 0 ? c0_lo : j % 3 == 1 ? c0_hi : rng.uniform(c0_lo, c0_hi));
    }
    // The extremes are reached: the farthest corner pushed out by the ball, and the DP extremes.
    Vec3 corner, towards;
    for (int a = 0; a < 3; ++a) {
      corner[a] = set.mid[a] + (set.mid[a] < 0 ? -set.box[a] : set.box[a]);
      towards[a] = set.mid[a] + (n[a] < 0 ? -set.box[a] : set.box[a]);
    }
    const Vec3 farthest = corner + set.ball * corner.normalized(), along = towards + set.ball * n;
    check(farthest, c0_lo);
    check(along, c0_lo);
    CHECK(farthest.norm() / c0_lo >= lsp_hi * (1 - 1e-9));
    if (along.dot(n) > 0) CHECK(along.dot(n) / c0_lo >= dp_hi * (1 - 1e-9));
  }
  CHECK(checked == 300 * 202);
}

TEST_CASE("fast path: the same bits for any block size and thread count, block plans included") {
  const Cloud c = noisy_wave(6000, 0.1, 0.004, 41);
  const Cloud q = every_kth(c, 2);
  // The third set stops many queries at K = 1 (min-support 400 > |S2|): pass 1 is then returned.
  EngineParams pass_one_returned = with_defaults(c);
  pass_one_returned.eps = 1e-4 * pass_one_returned.h;
  pass_one_returned.min_support = 400;
  for (const auto& prm : {resolve(Params::paper(), 0.0), with_defaults(c), pass_one_returned}) {
    std::vector<std::vector<Projection>> runs;
    for (const auto& [threads, block] :
         {std::pair{1, 1u}, std::pair{2, 17u}, std::pair{2, 256u}, std::pair{1, 5000u}}) {
      RunOptions o;
      o.threads = threads;
      o.block_size = block;
      runs.push_back(project_queries(c.view(), q.view(), prm, std::nullopt, o));
    }
    for (std::size_t r = 1; r < runs.size(); ++r) {
      bool same = true;
      for (std::size_t i = 0; i < q.size(); ++i)
        same = same && runs[r][i].point == runs[0][i].point &&
               runs[r][i].iterations == runs[0][i].iterations && runs[r][i].support == runs[0][i].support &&
               runs[r][i].t == runs[0][i].t;
      CHECK(same);
    }
  }
}

TEST_CASE("spatial order: consecutive queries are neighbours on a flat scan") {
  // A 200 x 200 lattice of unit spacing with heights 1000 x thinner: cells scaled to each axis's
  // own extent would give the heights as many bits as x and y, and split the curve by them first.
  Cloud flat;
  Random rng(7);
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) flat.push_point(i, j, 0.2 * rng.uniform(0, 1));
  const auto order = spatial_order(flat.view());
  std::vector<double> steps;
  for (std::size_t k = 1; k < order.size(); ++k)
    steps.push_back((flat.view().point(order[k]) - flat.view().point(order[k - 1])).norm());
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  CHECK(steps[steps.size() / 2] < 1.1);
}

TEST_CASE("fast path and direct: the same bits on every instruction set this CPU runs") {
  if (!test::runs_here(kernels::kernel_isas().size() >= 2,
                       "only the baseline instruction set runs on this CPU"))
    return;
  const Cloud c = noisy_wave(5000, 0.1, 0.004, 43);
  const Cloud q = every_kth(c, 3);
  const std::string before = kernels::kernel_isa();
  for (const auto& prm : {resolve(Params::paper(), 0.0), with_defaults(c)}) {
    for (const bool exact : {false, true}) {
      RunOptions o;
      o.exact = exact;
      std::vector<std::vector<Projection>> runs;
      for (const auto& isa : kernels::kernel_isas()) {
        REQUIRE(kernels::use_kernel_isa(isa));
        runs.push_back(project_queries(c.view(), q.view(), prm, std::nullopt, o));
      }
      for (std::size_t r = 1; r < runs.size(); ++r) {
        bool same = true;
        for (std::size_t i = 0; i < q.size(); ++i)
          same = same && runs[r][i].point == runs[0][i].point && runs[r][i].t == runs[0][i].t;
        CHECK(same);
      }
    }
  }
  REQUIRE(kernels::use_kernel_isa(before));
}

TEST_CASE("fast path and direct: the same bits where both end on a later pass's set") {
  // Both evaluations hand every set on in the index's order: pass 2 on, their sums, the fit and the
  // per-point scale's choices are the same operations on the same numbers.
  const Cloud c = noisy_wave(6000, 0.1, 0.004, 47);
  const Cloud q = every_kth(c, 3);
  const SpatialIndex index(c.view());
  const EngineParams automatic = resolve(Params{}, c.view(), index, RunOptions{});
  REQUIRE(automatic.fit_scales > 1);
  EngineParams mean = automatic;
  mean.fit = Fit::mean;
  for (const auto& prm : {automatic, mean}) {
    for (const auto& dir : {std::optional<Vec3>{}, std::optional<Vec3>{Vec3(0.3, -0.2, 1.0)}}) {
      RunOptions exact;
      exact.exact = true;
      const auto a = project_queries(c.view(), q.view(), prm, dir, exact, &index);
      FastCounters counters;
      const auto b = project_queries(c.view(), q.view(), prm, dir, RunOptions{}, &index, &counters);
      std::size_t later = 0, same = 0;
      for (std::size_t i = 0; i < q.size(); ++i) {
        if (a[i].iterations < 2) continue;
        ++later;
        same += a[i].point == b[i].point && a[i].direction == b[i].direction && a[i].t == b[i].t &&
                a[i].iterations == b[i].iterations && a[i].support == b[i].support &&
                a[i].surface == b[i].surface;
      }
      CHECK(later == q.size());
      CHECK(same == later);
      CHECK(counters.fallbacks + counters.direct_by_cost < q.size() / 10);  // the fast path answered
    }
  }
}

TEST_CASE("block expansions hold the exact sums of their nodes for every query of the block") {
  Random rng(29);
  std::size_t checked = 0, narrow = 0, nodes = 0;
  double worst = 0.0;
  BlockExpansion e;
  const auto clouds = adversarial_clouds(6000, 21, 800, 5);
  for (const Cloud* c : {&clouds[0], &clouds[1], &clouds[2], &clouds[3]}) {
    const SpatialIndex index(c->view(), 8);
    const CloudView pts = index.points();
    const double spacing = estimate_spacing(c->view());
    // The point of least x: a block on the cloud's edge has its whole far field on one side, where
    // the odd-order terms of the expansion add up instead of cancelling.
    const std::size_t edge =
        static_cast<std::size_t>(std::min_element(c->x.begin(), c->x.end()) - c->x.begin());
    for (int k = 0; k < 16; ++k) {
      const std::size_t at =
          k % 4 == 1 ? edge : static_cast<std::size_t>(rng.uniform() * static_cast<double>(c->size()));
      const Vec3 centre(c->x[at], c->y[at], c->z[at] + (k % 4 == 0 ? rng.uniform(-30, 30) * spacing : 0.0));
      const Vec3 half(rng.uniform(0, 5) * spacing, rng.uniform(0, 5) * spacing, rng.uniform(0, 2) * spacing);
      const double h = spacing * rng.uniform(0.5, 8.0), tolerance = std::pow(10.0, -rng.uniform(2.5, 4));
      e.reset(centre - half, centre + half, h, index.origin());
      std::vector<std::uint32_t> stack = {0};
      while (!stack.empty()) {
        const std::uint32_t i = stack.back();
        stack.pop_back();
        const IndexNode& nd = index.nodes()[i];
        if (nd.end == nd.begin) continue;
        const double d2 = box_to_box_squared_distance(nd, centre - half, centre + half);
        if (e.accepts(nd, d2, tolerance))
          e.add(nd, i, d2);
        else if (!index.is_leaf(i))
          stack.insert(stack.end(), {2 * i + 2, 2 * i + 1});
      }
      if (e.empty()) continue;
      nodes += e.nodes().size();
      for (int j = 0; j < 12; ++j) {
        Vec3 qv = centre;  // corners, then random points of the box
        for (int a = 0; a < 3; ++a)
          qv[a] += half[a] * (j < 8 ? ((j >> a) & 1 ? 1.0 : -1.0) : rng.uniform(-1, 1));
        const double q[3] = {qv.x(), qv.y(), qv.z()};
        const auto scale = kernels::weight_scale(index.nearest_squared_distance(q), h);
        FarFieldBounds b;
        REQUIRE(e.bounds(q, scale, b));
        double c0 = 0.0, cs[3] = {0.0, 0.0, 0.0};
        std::size_t count = 0;
        for (const std::uint32_t i : e.nodes()) {
          const IndexNode& nd = index.nodes()[i];
          test::add_direct_sums(pts, nd.begin, nd.end, q, scale, c0, cs);
          count += nd.end - nd.begin;
        }
        ++checked;
        const double slack = 1e-13 * static_cast<double>(count);  // the brute-force sums' own rounding
        REQUIRE(c0 >= b.c0_lo - slack * c0);
        REQUIRE(c0 <= b.c0_hi + slack * c0);
        const double magnitude = std::max({b.magnitude[0], b.magnitude[1], b.magnitude[2]});
        REQUIRE(test::outside_box(cs, b.c.mid, b.c.box) <= b.c.ball + slack * magnitude);
        for (int a = 0; a < 3; ++a)  // how far inside its set's extent the exact sum lies
          worst = std::max(worst, std::abs(cs[a] - b.c.mid[a]) / (b.c.box[a] + b.c.ball));
        // The expansion must be doing something: narrower than the nodes' first-order boxes.
        auto alpha = [&](double d2) {
          const double u = d2 * scale.inv_r2;
          return 1.0 / (scale.bias + u * u);
        };
        double first_order = 0.0;
        for (const std::uint32_t i : e.nodes()) {
          const IndexNode& nd = index.nodes()[i];
          first_order += (nd.end - nd.begin) *
                         (alpha(box_min_squared_distance(nd, q)) - alpha(box_max_squared_distance(nd, q)));
        }
        narrow += b.c0_hi - b.c0_lo < 0.25 * first_order;
      }
      const double outside[3] = {centre.x() + 2 * half.x() + spacing, centre.y(), centre.z()};
      FarFieldBounds b;
      CHECK_FALSE(e.bounds(outside, kernels::weight_scale(0.0, h), b));
    }
  }
  MESSAGE(checked << " queries checked against " << nodes << " expanded nodes, " << narrow
                  << " with c0 under a quarter of the first-order width, worst " << worst);
  CHECK(checked > 400);
  CHECK(narrow > checked / 3);
  // The estimate itself is close: its error is 0.16 of the half-width at worst (0.6 without the
  // cubic terms in delta, which the bounds alone do not catch: they are that loose).
  CHECK(worst < 0.3);
}

TEST_CASE(
    "min-support at pass 1 (spec §4): the m heaviest points, fast = direct where the rule fires for most "
    "queries") {
  // h below the spacing: S2 of pass 1 holds fewer than m points for nearly every query.
  const Cloud sphere = noisy_sphere(3000, 1.0, 0.01, 21);
  Cloud dups = noisy_wave(1500, 0.1, 0.004, 22);
  for (std::size_t i = 0; i < 1500; ++i)
    dups.push_point(dups.x[i % 40], dups.y[i % 40], dups.z[i % 40]);  // many exact duplicates
  for (const Cloud* c : std::initializer_list<const Cloud*>{&sphere, &dups}) {
    const double spacing = estimate_spacing(c->view());
    const Cloud q = every_kth(*c, 7);
    for (const std::size_t m : {8, 64, 256}) {
      Params p;
      p.scale = 0.5 * spacing;
      p.min_support = m;
      const auto prm = resolve(p, spacing);
      const auto cmp = compare(*c, q, prm);
      MESSAGE(c->size() << " points, m = " << m << ": " << cmp.counters.heaviest << " of " << cmp.queries
                        << " queries took the m heaviest, " << cmp.counters.heaviest_first
                        << " of them before any far-field bound, " << cmp.counters.tightened
                        << " exact pass 1, " << cmp.counters.fallbacks << " fallbacks");
      CHECK(cmp.mismatches == 0);
      CHECK(cmp.counters.heaviest > (m >= 64 ? cmp.queries / 2 : 0));
      CHECK(cmp.counters.heaviest_first > (m >= 64 ? cmp.queries / 2 : 0));
      CHECK(cmp.counters.tightened == 0);
      // Every returned p* comes from a local set of at least m points.
      const auto results = project_queries(c->view(), q.view(), prm, std::nullopt, RunOptions{});
      CHECK(std::all_of(results.begin(), results.end(),
                        [&](const Projection& r) { return r.support >= m && r.iterations >= 2; }));
    }
  }
}

TEST_CASE(
    "min-support at pass 1: fast = direct on the adversarial clouds where the m heaviest are certain before "
    "the far field, LSP and DP, the mean and the quadric at its own h") {
  // The defaults' shape (auto_params.cpp): an LSP h whose pass-1 ball holds fewer than m points,
  // the fit weighing S_K with a larger h. Duplicates, ties, far queries, tiny and huge coordinates.
  const auto clouds = adversarial_clouds(3000, 31, 400, 9);
  std::size_t total = 0, first = 0, mismatches = 0;
  for (const Cloud& c : clouds) {
    Cloud q = every_kth(c, 11);
    q.push_point(c.x[0], c.y[0], c.z[0] + 0.05);  // off the cloud
    const double spacing = estimate_spacing(c.view());
    for (const Fit fit : {Fit::mean, Fit::quadric})
      for (const std::size_t m : {32, 128}) {
        Params p;
        p.fit = fit;
        p.scale = 0.6 * spacing;
        p.min_support = m;
        EngineParams prm = resolve(p, spacing);
        prm.tuning.fit_h = 2.5 * prm.h;
        for (const auto& dir : {std::optional<Vec3>(), std::optional<Vec3>(Vec3(0.2, -0.1, 1.0))}) {
          const auto cmp = compare(c, q, prm, dir);
          total += cmp.queries;
          first += cmp.counters.heaviest_first;
          mismatches += cmp.mismatches;
        }
      }
  }
  MESSAGE(total << " queries compared, " << first << " certain before the far field");
  CHECK(first > total / 2);
  CHECK(mismatches == 0);
}

TEST_CASE(
    "min-support at pass 1: the direct evaluation follows the literal spec, clouds smaller than m stop at "
    "pass 1") {
  Random rng(5);
  Cloud c;
  for (int i = 0; i < 300; ++i)
    c.push_point(std::round(rng.uniform(-1, 1) * 10) / 10, std::round(rng.uniform(-1, 1) * 10) / 10,
                 0.02 * rng.normal());
  std::vector<Vec3> pts;
  for (std::size_t i = 0; i < c.size(); ++i) pts.push_back(c.point(i));
  DirectScratch s;
  for (const std::size_t m : {1, 5, 40, 256}) {
    EngineParams prm;
    prm.h = 0.02;
    prm.eps = 0.0;
    prm.min_support = m;
    prm.fit = Fit::mean;  // the literal spec's p*
    for (std::size_t i = 0; i < c.size(); i += 13) {
      const auto lit = test::literal_point_lsp(pts, c.point(i), prm);
      const auto r = project_lsp_direct(c.view(), c.point(i), prm, s);
      CHECK(r.iterations == lit.K);
      CHECK(r.support == lit.support);
      CHECK(r.stop == lit.stop);
      CHECK((r.point - lit.point).norm() < 1e-12);
      CHECK(r.support >= m);
      CHECK(r.iterations >= 2);
    }
  }
  // Fewer points than m: pass 1 keeps the whole cloud and min-support stops there, in both paths.
  const Cloud small = test::make_cloud({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {5, 5, 5}});
  EngineParams prm;
  prm.h = 0.1;
  prm.eps = 0.0;
  prm.min_support = 16;
  const auto r = project_lsp_direct(small.view(), Vec3(0, 0, 0), prm, s);
  CHECK(r.iterations == 1);
  CHECK(r.support == 5);
  CHECK(r.stop == StopReason::min_support);
  CHECK(compare(small, small, prm).mismatches == 0);
}

TEST_CASE("min-support at pass 1 denoises where pass 1 used to return the whole cloud's mean") {
  // The sphere: 5000 points, h = 1.2 spacings (sqrt(area / N) = 0.050), m = 24, where 98 %
  // of the points used to return pass 1 (8.0e-3 -> 7.6e-3).
  const Cloud c = noisy_sphere(5000, 1.0, 0.01, 8);
  Params p;
  p.scale = 1.2 * std::sqrt(4 * std::acos(-1.0) / 5000);
  p.min_support = 24;
  p.fit = Fit::mean;  // the rule's effect on the paper's p*
  const auto prm = resolve(p, 0.0);
  FastCounters counters;
  const auto results =
      project_queries(c.view(), c.view(), prm, std::nullopt, RunOptions{}, nullptr, &counters);
  double before = 0, after = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    before += distance_to_sphere(c.point(i), 1.0);
    after += distance_to_sphere(results[i].point, 1.0);
  }
  MESSAGE("mean distance to the sphere: before "
          << before / c.size() << ", after " << after / c.size() << "; " << counters.heaviest
          << " queries took the m heaviest, " << counters.tightened << " exact pass 1");
  CHECK(after < 0.4 * before);
  CHECK(counters.tightened == 0);
}

TEST_CASE(
    "fast path = direct for every fit: the quadric on the same S_K at any scale, LSP and DP, adversarial "
    "clouds") {
  const auto clouds = adversarial_clouds(3000, 31, 400, 9);
  std::size_t total = 0, mismatches = 0, quadric = 0, rescaled = 0, reweighted = 0, weighted_total = 0,
              widened_total = 0, widened_moved = 0, grown_total = 0, grown_moved = 0, flat_total = 0,
              flat_moved = 0;
  for (const Cloud* c : {&clouds[0], &clouds[1], &clouds[2], &clouds[3]}) {
    Cloud q = every_kth(*c, 11);
    q.push_point(c->x[0], c->y[0], c->z[0] + 0.05);  // off the cloud
    for (const Fit fit : {Fit::mean, Fit::quadric})
      for (const std::size_t m : {24, 96}) {
        Params p;
        p.fit = fit;
        p.min_support = m;
        const auto prm = resolve(p, estimate_spacing(c->view()));
        // LSP and DP: both evaluations, counted into `compared`.
        const auto compare_both = [&](const EngineParams& params, std::size_t& compared) {
          for (const auto& dir : {std::optional<Vec3>(), std::optional<Vec3>(Vec3(0.2, -0.1, 1.0))}) {
            const auto cmp = compare(*c, q, params, dir);
            compared += cmp.queries;
            mismatches += cmp.mismatches;
          }
        };
        compare_both(prm, total);
        if (fit == Fit::quadric) {
          const auto r = project_queries(c->view(), q.view(), prm, std::nullopt, RunOptions{});
          quadric += summarize(r).surfaces[static_cast<int>(FittedSurface::quadric)];
          // The per-point scale, held to half the median residual so that many points take a
          // smaller one: both evaluations still fit the same numbers.
          std::vector<double> residuals;
          for (const auto& p1 : r)
            if (p1.surface == FittedSurface::quadric) residuals.push_back(p1.residual);
          if (residuals.empty()) continue;  // too few points for a quadric at m = 24
          std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
          EngineParams scaled = prm;
          scaled.fit_scales = 3;
          scaled.tuning.fit_residual = 0.5 * residuals[residuals.size() / 2];
          compare_both(scaled, total);
          const auto s = project_queries(c->view(), q.view(), scaled, std::nullopt, RunOptions{});
          for (std::size_t i = 0; i < r.size(); ++i) rescaled += s[i].point != r[i].point;
          // The normal weights: the points' normals within 3 spacings, a 10-degree bandwidth.
          EngineParams weighted = scaled;
          weighted.tuning.normal_radius = 3.0 * prm.spacing;
          weighted.tuning.normal_bandwidth = 10.0;
          compare_both(weighted, weighted_total);
          const auto w = project_queries(c->view(), q.view(), weighted, std::nullopt, RunOptions{});
          for (std::size_t i = 0; i < r.size(); ++i) reweighted += w[i].point != s[i].point;
          // The fit's own h, 1.6 x the LSP's, at every scale and with the normal weights.
          EngineParams widened = weighted;
          widened.tuning.fit_h = 1.6 * prm.h;
          compare_both(widened, widened_total);
          const auto f = project_queries(c->view(), q.view(), widened, std::nullopt, RunOptions{});
          for (std::size_t i = 0; i < r.size(); ++i) widened_moved += f[i].point != w[i].point;
          // S_K 1.5 x larger, kept where its fit passes at 1 standard deviation, its m nearest
          // elsewhere.
          EngineParams grown = widened;
          grown.tuning.fit_core = m;
          grown.min_support = m + m / 2;
          compare_both(grown, grown_total);
          const auto g = project_queries(c->view(), q.view(), grown, std::nullopt, RunOptions{});
          for (std::size_t i = 0; i < r.size(); ++i) grown_moved += g[i].point != f[i].point;
          // The grown set fitted whole first only where its core's normals agree with q's.
          EngineParams flat_first = grown;
          flat_first.tuning.fit_whole_where_flat = true;
          compare_both(flat_first, flat_total);
          const auto t = project_queries(c->view(), q.view(), flat_first, std::nullopt, RunOptions{});
          for (std::size_t i = 0; i < r.size(); ++i) flat_moved += t[i].point != g[i].point;
        }
      }
  }
  MESSAGE(total << " queries compared, " << weighted_total << " with normal weights, " << quadric
                << " LSP results on a quadric, " << rescaled << " on a smaller scale, " << reweighted
                << " moved by normal weights, " << widened_total << " with the fit's h widened, "
                << widened_moved << " moved by it, " << grown_total << " with a grown set, " << grown_moved
                << " moved by it, " << flat_total << " with the whole set only where flat, " << flat_moved
                << " moved by it");
  CHECK(quadric > total / 8);
  CHECK(rescaled > quadric / 8);
  CHECK(reweighted > quadric / 8);
  CHECK(widened_moved > quadric / 8);
  CHECK(grown_moved > quadric / 8);
  CHECK(flat_moved > quadric / 20);  // to the core where the whole set's fit passed
  CHECK(mismatches == 0);
}
