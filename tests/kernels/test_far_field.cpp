// The far-node bound kernel on the index's own records: bounds that hold the brute-force sums, the
// same bits (rows and totals) on every instruction set, and rows that do not depend on a node's
// place in the batch.
#include "engine/index.hpp"
#include "kernels/far_field.hpp"
#include "kernels/weights.hpp"
#include "ops/synthetic.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

using namespace lsproj;
using namespace lsproj::kernels;

namespace {

// The kernel's columns: dmin2, c0_lo, c0_hi, c_mid (3), c_box (3), c_ball, magnitude (3).
constexpr int kColumns = 13, kMid = 3, kBox = 6, kBall = 9, kMagnitude = 10;
struct Rows {
  std::vector<double> col[kColumns];
  explicit Rows(std::size_t n) {
    for (auto& c : col) c.assign(n + kBoundBatch, 0.0);
  }
  NodeBoundColumns out() {
    return {col[0].data(),
            col[1].data(),
            col[2].data(),
            {col[kMid].data(), col[kMid + 1].data(), col[kMid + 2].data()},
            {col[kBox].data(), col[kBox + 1].data(), col[kBox + 2].data()},
            col[kBall].data(),
            {col[kMagnitude].data(), col[kMagnitude + 1].data(), col[kMagnitude + 2].data()}};
  }
};

}  // namespace

TEST_CASE(
    "far-node bound kernel: bounds hold the exact sums, the same bits on every set and batch position") {
  Random rng(71);
  // The index's own records (engine/index builds them) over a noisy patch at georeferenced coordinates.
  Cloud cloud = noisy_wave(3000, 0.1, 0.004, 72);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    cloud.x[i] = 5e5 + 120.0 * cloud.x[i];
    cloud.y[i] = -2e3 + 60.0 * cloud.y[i];
    cloud.z[i] = 10.0 + 4.0 * cloud.z[i];
  }
  const SpatialIndex index(cloud.view(), 8);
  const std::span<const NodeRecord> records = index.records();
  const Vec3& o = index.origin();
  std::vector<std::uint32_t> nodes;  // 29 nodes of every depth, leaves included
  for (std::uint32_t i = 1; nodes.size() < 29; i += 37)
    nodes.push_back(i % static_cast<std::uint32_t>(index.nodes().size()));
  const std::string before = kernel_isa();
  std::size_t checked = 0, rows_compared = 0;
  for (int k = 0; k < 6; ++k) {
    const double q[3] = {5e5 + rng.uniform(-20, 140), -2e3 + rng.uniform(-20, 80), 10.0 + rng.uniform(-5, 5)};
    const double h = rng.uniform(0.3, 3.0);
    // The gathered ball's radius for a nearest distance of 0 (kernels/weights.hpp's scale).
    const WeightScale scale = weight_scale(0.0, h);
    const double r2 = std::sqrt(10.0) / scale.inv_r2 * (1 + 1e-9);
    const FarQuery query{{q[0], q[1], q[2]}, {o[0], o[1], o[2]}, scale};
    // Every batch length 0..29 of a shuffled order, under every set, against the baseline.
    std::vector<std::uint32_t> ids(nodes.size());
    for (std::uint32_t i = 0; i < ids.size(); ++i)
      ids[i] = nodes[(i * 7 + static_cast<std::uint32_t>(k)) % ids.size()];
    for (std::size_t n = 0; n <= ids.size(); ++n) {
      const std::span<const std::uint32_t> batch(ids.data(), n);
      REQUIRE(use_kernel_isa("baseline"));
      Rows base(n);
      const NodeBoundTotals base_totals = far_node_bounds(records, batch, query, r2, base.out());
      // The totals: the bound rows' sums and count.
      std::size_t count = 0;
      double c0_hi = 0.0, c_mid0 = 0.0;
      for (std::size_t j = 0; j < n; ++j)
        if (base.col[0][j] > r2) {
          ++count;
          c0_hi += base.col[2][j];
          c_mid0 += base.col[kMid][j];
        }
      CHECK(base_totals.count == count);
      CHECK(std::abs(base_totals.c0_hi - c0_hi) <= 1e-12 * c0_hi);
      CHECK(std::abs(base_totals.c_mid[0] - c_mid0) <= 1e-12 * base_totals.magnitude[0]);
      for (const auto& isa : kernel_isas()) {
        CAPTURE(isa);
        REQUIRE(use_kernel_isa(isa));
        Rows r(n);
        const NodeBoundTotals totals = far_node_bounds(records, batch, query, r2, r.out());
        CHECK(totals.count == base_totals.count);
        CHECK(totals.c0_lo == base_totals.c0_lo);
        CHECK(totals.c0_hi == base_totals.c0_hi);
        for (int a = 0; a < 3; ++a) {
          CHECK(totals.c_mid[a] == base_totals.c_mid[a]);
          CHECK(totals.c_box[a] == base_totals.c_box[a]);
          CHECK(totals.magnitude[a] == base_totals.magnitude[a]);
        }
        CHECK(totals.c_ball == base_totals.c_ball);
        for (int c = 0; c < kColumns; ++c)
          for (std::size_t j = 0; j < n; ++j) {
            CHECK(r.col[c][j] == base.col[c][j]);
            ++rows_compared;
          }
      }
      // A node's row does not depend on its place: the last one equals it bounded alone.
      if (n == 0) continue;
      Rows alone(1);
      far_node_bounds(records, batch.subspan(n - 1), query, r2, alone.out());
      for (int c = 0; c < kColumns; ++c) CHECK(alone.col[c][0] == base.col[c][n - 1]);
    }
    // The bounds against the brute-force sums, for the nodes beyond the ball.
    Rows all(ids.size());
    far_node_bounds(records, ids, query, r2, all.out());
    for (std::size_t j = 0; j < ids.size(); ++j) {
      if (!(all.col[0][j] > r2)) continue;
      const IndexNode& nd = index.nodes()[ids[j]];
      double c0 = 0.0, cs[3] = {0.0, 0.0, 0.0};
      test::add_direct_sums(index.points(), nd.begin, nd.end, q, scale, c0, cs);
      const double slack =
          1e-13 * static_cast<double>(nd.end - nd.begin);  // the brute-force sums' own rounding
      CHECK(c0 >= all.col[1][j] - slack * c0);
      CHECK(c0 <= all.col[2][j] + slack * c0);
      const double mid[3] = {all.col[kMid][j], all.col[kMid + 1][j], all.col[kMid + 2][j]};
      const double box[3] = {all.col[kBox][j], all.col[kBox + 1][j], all.col[kBox + 2][j]};
      const double magnitude =
          std::max({all.col[kMagnitude][j], all.col[kMagnitude + 1][j], all.col[kMagnitude + 2][j]});
      CHECK(test::outside_box(cs, mid, box) <= all.col[kBall][j] + slack * magnitude);
      ++checked;
    }
  }
  REQUIRE(use_kernel_isa(before));
  MESSAGE(checked << " nodes checked against brute force, " << rows_compared
                  << " row values compared across sets");
  CHECK(rows_compared > 10000);
  CHECK(checked > 50);
}
