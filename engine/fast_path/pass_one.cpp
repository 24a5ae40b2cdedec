#include "engine/fast_path/pass_one.hpp"

namespace lsproj {

using namespace detail;

void FastScratch::FarRows::resize(std::size_t n) {
  size_ = n;
  if (n + kernels::kBoundBatch <= node.size()) return;  // the kernel writes whole batches past the end
  const std::size_t grown = std::max<std::size_t>(n + kernels::kBoundBatch, 2 * node.size());
  for (auto* c : {&dmin2, &c0_lo, &c0_hi, &c_mid[0], &c_mid[1], &c_mid[2], &c_box[0], &c_box[1], &c_box[2],
                  &c_ball, &magnitude[0], &magnitude[1], &magnitude[2]})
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

FarFieldBounds bound_far_node(const SpatialIndex& index, std::uint32_t i, const double q[3],
                              const kernels::WeightScale& scale) {
  FastScratch::FarRows rows;
  rows.resize(1);
  kernels::far_node_bounds(index.records(), {&i, 1}, far_query(index, q, scale), 0.0, rows.from(0));
  rows.node[0] = i;
  return rows[0];
}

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
      const double nearest = std::max(0.0, std::abs(c.mid[a]) - c.box[a]),
                   farthest = std::abs(c.mid[a]) + c.box[a];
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

namespace detail {

// Pass 1's sums over the whole cloud, leaf by leaf in index order: the same bits whatever the
// bounds opened for this query (the result must not depend on block plans or refinement order).
kernels::Moments exact_pass_one(const SpatialIndex& index, const double q[3],
                                const kernels::WeightScale& scale) {
  kernels::Moments total{0.0, 0.0, 0.0, 0.0, 0.0};
  const CloudView pts = index.points();
  for (std::size_t i = index.first_leaf(); i < index.nodes().size(); ++i) {
    const IndexNode& nd = index.nodes()[i];
    const std::size_t count = nd.end - nd.begin;
    if (count == 0) continue;
    const auto x = pts.x.subspan(nd.begin, count), y = pts.y.subspan(nd.begin, count),
               z = pts.z.subspan(nd.begin, count);
    const auto m = kernels::weighted_moments_at(x, y, z, q, scale);
    total.c0 += m.c0;
    total.cx += m.cx;
    total.cy += m.cy;
    total.cz += m.cz;
  }
  return total;
}

}  // namespace detail
}  // namespace lsproj
