#include "engine/far_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lsproj {

namespace {

constexpr double kUnit = std::numeric_limits<double>::epsilon();

// Beyond rho = 2 (units of h) the kernel phi(s) = 1 / (1 + s^2), s = |y|^2, has bias 1 <= s^2 / 10,
// where sup|D^3 alpha| and sup|D^3 (alpha y)| are bounded by kernels/weights.hpp's constants,
// |D alpha| <= 4 rho^-5, |D (alpha y)| <= 5 rho^-4, |D^2 alpha| <= 28 rho^-6, |D^2 (alpha y)| <= 36 rho^-5.
constexpr double kMinSeparation2 = 4.0;
constexpr double kThird0 = kernels::kThirdWeightTerm, kThird1 = kernels::kThirdMomentTerm;

double cubic(const double k[4], double d) { return k[0] + d * (k[1] + d * (k[2] + d * k[3])); }

}  // namespace

Multipole node_multipole(const IndexNode& nd, const double x[3], double k, double bias) {
  return kernels::multipole(static_cast<double>(nd.end - nd.begin), nd.scatter, x, k, bias);
}

void BlockExpansion::reset(const Vec3& lo, const Vec3& hi, double h, const Vec3& origin) {
  std::vector<std::uint32_t> nodes = std::move(nodes_);  // keeps its capacity: no allocation per block
  nodes.clear();
  *this = BlockExpansion{};
  nodes_ = std::move(nodes);
  h_ = h;
  inv_h_ = 1.0 / h;
  lo_ = lo;
  hi_ = hi;
  centre_ = (lo + hi) / 2;
  origin_ = origin;
  half_diagonal_ = (hi - lo).norm() / 2 * inv_h_ * (1 + 1e-12);
}

bool BlockExpansion::accepts(const IndexNode& nd, double box_d2, double tolerance) const {
  const double k = inv_h_ * inv_h_, rho2 = box_d2 * k;
  if (!(rho2 >= kMinSeparation2)) return false;
  const double tr = (nd.scatter[0] + nd.scatter[3] + nd.scatter[5]) * k;
  return kernels::moment_remainder(1.0 / (rho2 * rho2 * rho2), nd.spread * inv_h_, tr, static_cast<double>(nd.end - nd.begin),
                                   half_diagonal_) < tolerance;
}

void BlockExpansion::add(const IndexNode& nd, std::uint32_t node, double box_d2) {
  nodes_.push_back(node);
  nearest_d2_ = nodes_.size() == 1 ? box_d2 : std::min(nearest_d2_, box_d2);
  const double k = inv_h_ * inv_h_, cnt = static_cast<double>(nd.end - nd.begin), dmax = half_diagonal_;
  double y[3], reach[3], offset2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    y[a] = (nd.sum[a] / cnt - (centre_[a] - origin_[a])) * inv_h_;
    const double node_reach = std::max(std::abs(nd.lo[a] - origin_[a]), std::abs(nd.hi[a] - origin_[a]));
    const double box_reach = std::max(std::abs(lo_[a] - origin_[a]), std::abs(hi_[a] - origin_[a]));
    offset2 += (node_reach + box_reach) * (node_reach + box_reach);
    reach[a] = std::max(std::abs(nd.hi[a] - lo_[a]), std::abs(hi_[a] - nd.lo[a]));
  }
  // |computed mean - mean| and the offsets' rounding, units of h (as in engine/fast_lsp.cpp).
  const double eta = 128.0 * kUnit * std::sqrt(offset2) * inv_h_;
  position_error_ = std::max(position_error_, eta);

  // At delta = 0 the expansion is the node's multipole at the box's centre; the delta terms reuse its derivatives.
  const Multipole p = node_multipole(nd, y, k, 1.0);
  const double phi = p.phi, phi1 = p.phi1, phi2 = p.phi2, tr = p.tr;
  const double s = y[0] * y[0] + y[1] * y[1] + y[2] * y[2];

  a0_ += p.c0;
  w_ += cnt * phi1;
  size_c0_ += p.c0_size + 2.0 * cnt * std::abs(phi1) * std::sqrt(s) * dmax + cnt * (std::abs(phi1) + 2.0 * std::abs(phi2) * s) * dmax * dmax;
  for (int a = 0; a < 3; ++a) {
    b0_[a] -= 2.0 * cnt * phi1 * y[a];
    a_[a] += p.c[a];
    v_[a] += cnt * phi1 * y[a];
    size_c_[a] += p.c_size[a] + cnt * (2.0 * std::abs(phi1 * y[a]) * std::sqrt(s) + phi) * dmax +
                  cnt * (std::abs(phi1 * y[a]) + 2.0 * std::abs(phi2 * y[a]) * s + 2.0 * std::abs(phi1) * std::sqrt(s)) * dmax * dmax;
    for (int b = 0; b < 3; ++b) {
      u_[a][b] += 2.0 * cnt * phi2 * y[a] * y[b];
      b_[a][b] -= cnt * (2.0 * phi1 * y[a] * y[b] + (a == b ? phi : 0.0));
      for (int c = 0; c < 3; ++c) t_[a][b][c] += 2.0 * cnt * phi2 * y[a] * y[b] * y[c];
    }
  }

  // Third-order remainder (1/6) sup|D^3| sum |e_i|^3 <= (1/6) sup|D^3| (spread + D)(tr M + cnt D^2).
  const double rho2 = box_d2 * k, rho = std::sqrt(rho2), rho4 = rho2 * rho2, rho6 = rho4 * rho2;
  const double spread = nd.spread * inv_h_;
  const double k0 = kThird0 / (rho6 * rho), k1 = kThird1 / rho6;
  const double c0_terms[4] = {spread * tr, tr, spread * cnt, cnt};
  for (int e = 0; e < 4; ++e) {
    rem_c0_[e] += k0 * c0_terms[e];
    rem_c_[e] += k1 * c0_terms[e];
  }
  // The means' rounding eta moves sum e_i by cnt eta: first order, and its second-order cross terms.
  pad_c0_ += cnt * (4.0 / (rho4 * rho) * eta + 28.0 / rho6 * (eta * eta + 2.0 * eta * dmax));
  pad_c_ += cnt * (5.0 / rho4 * eta + 36.0 / (rho4 * rho) * (eta * eta + 2.0 * eta * dmax));
  const double alpha_hi = 1.0 / (1.0 + rho4);
  for (int a = 0; a < 3; ++a) magnitude_[a] += alpha_hi * cnt * reach[a];
}

bool BlockExpansion::bounds(const double q[3], const kernels::WeightScale& scale, FarFieldBounds& out) const {
  // The query's weights are those of h divided by its bias (kernels/weights.hpp).
  if (!(scale.bias > 1e-250)) return false;
  const double factor = 1.0 / scale.bias;
  double delta[3], dd = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (!(q[a] >= lo_[a] && q[a] <= hi_[a])) return false;
    delta[a] = (q[a] - centre_[a]) * inv_h_;
    dd += delta[a] * delta[a];
  }
  const double dlen = std::sqrt(dd);
  if (!(dlen <= half_diagonal_)) return false;
  const double D = dlen + position_error_;
  const double rounding = (static_cast<double>(nodes_.size()) + 200.0) * 4.0 * kUnit;

  double c0 = a0_ + w_ * dd, vd = 0.0;
  for (int a = 0; a < 3; ++a) {
    c0 += b0_[a] * delta[a];
    vd += v_[a] * delta[a];
    for (int b = 0; b < 3; ++b) c0 += u_[a][b] * delta[a] * delta[b];
  }
  const double pad0 = cubic(rem_c0_, D) + pad_c0_ + rounding * size_c0_;
  out.c0_lo = std::max(0.0, (c0 - pad0) * factor * (1 - 4 * kUnit));
  out.c0_hi = (c0 + pad0) * factor * (1 + 4 * kUnit);
  const double rem = cubic(rem_c_, D) + pad_c_;
  for (int a = 0; a < 3; ++a) {
    double c = a_[a] + v_[a] * dd + 2.0 * delta[a] * vd;
    for (int b = 0; b < 3; ++b) {
      c += b_[a][b] * delta[b];
      for (int e = 0; e < 3; ++e) c += t_[a][b][e] * delta[b] * delta[e];
    }
    const double pad = (rem + rounding * size_c_[a]) * h_ * factor * (1 + 4 * kUnit);
    const double mid = c * h_ * factor;
    out.c_lo[a] = mid - pad - 4 * kUnit * std::abs(mid);
    out.c_hi[a] = mid + pad + 4 * kUnit * std::abs(mid);
    out.magnitude[a] = magnitude_[a] * factor * (1 + 4 * kUnit);
  }
  return true;
}

}  // namespace lsproj
