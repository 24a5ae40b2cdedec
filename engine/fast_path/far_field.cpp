#include "engine/fast_path/far_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lsproj {

namespace {

constexpr double kUnit = std::numeric_limits<double>::epsilon();
constexpr int kTerms = BlockExpansion::kTerms;
using kernels::kThirdAxes;
using kernels::kThirdIndex;

// Beyond rho = 2 (units of h) the kernel phi(s) = 1 / (1 + s^2), s = |y|^2, has bias 1 <= s^2 / 10,
// where the derivative bounds of kernels/weights.hpp hold, and |D alpha| <= 4 rho^-5,
// |D (alpha y)| <= 5 rho^-4, |D^2 alpha| <= 28 rho^-6, |D^2 (alpha y)| <= 36 rho^-5.
constexpr double kMinSeparation2 = 4.0;

double cubic(const double k[4], double d) {
  return k[0] + d * (k[1] + d * (k[2] + d * k[3]));
}

// How many orderings of its three axes give the same product (1, 3 or 6).
double multiplicity(int e) {
  const int i = kThirdAxes[e][0], j = kThirdAxes[e][1], k = kThirdAxes[e][2];
  return i == j && j == k ? 1.0 : (i == j || j == k || i == k) ? 3.0 : 6.0;
}

void monomials(const double d[3], double m[kTerms]) {
  m[0] = 1.0;
  for (int a = 0; a < 3; ++a) m[1 + a] = d[a];
  for (int e = 0; e < 6; ++e) m[4 + e] = d[kScatterRow[e]] * d[kScatterCol[e]];
  for (int e = 0; e < 10; ++e) m[10 + e] = d[kThirdAxes[e][0]] * d[kThirdAxes[e][1]] * d[kThirdAxes[e][2]];
}

// A kernel's value and derivatives in y up to the third (symmetric entries once, in the orders of
// the scatter and of the third moments).
struct Derivatives {
  double v, d1[3], d2[6], d3[10];
};

// phi(|y|^2) from phi's derivatives in s.
Derivatives weight_derivatives(const double y[3], const Multipole& p) {
  Derivatives w;
  w.v = p.phi;
  for (int i = 0; i < 3; ++i) w.d1[i] = 2.0 * p.phi1 * y[i];
  for (int e = 0; e < 6; ++e) {
    const int i = kScatterRow[e], j = kScatterCol[e];
    w.d2[e] = 4.0 * p.phi2 * y[i] * y[j] + (i == j ? 2.0 * p.phi1 : 0.0);
  }
  for (int e = 0; e < 10; ++e) {
    const int i = kThirdAxes[e][0], j = kThirdAxes[e][1], k = kThirdAxes[e][2];
    w.d3[e] = 8.0 * p.phi3 * y[i] * y[j] * y[k] +
              4.0 * p.phi2 * ((i == j ? y[k] : 0.0) + (i == k ? y[j] : 0.0) + (j == k ? y[i] : 0.0));
  }
  return w;
}

// y_a phi(|y|^2), by the product rule from phi's derivatives w.
Derivatives moment_derivatives(const Derivatives& w, const double y[3], int a) {
  Derivatives g;
  g.v = y[a] * w.v;
  for (int i = 0; i < 3; ++i) g.d1[i] = (i == a ? w.v : 0.0) + y[a] * w.d1[i];
  for (int e = 0; e < 6; ++e) {
    const int i = kScatterRow[e], j = kScatterCol[e];
    g.d2[e] = (i == a ? w.d1[j] : 0.0) + (j == a ? w.d1[i] : 0.0) + y[a] * w.d2[e];
  }
  for (int e = 0; e < 10; ++e) {
    const int i = kThirdAxes[e][0], j = kThirdAxes[e][1], k = kThirdAxes[e][2];
    g.d3[e] = (i == a ? w.d2[kScatterIndex[j][k]] : 0.0) + (j == a ? w.d2[kScatterIndex[i][k]] : 0.0) +
              (k == a ? w.d2[kScatterIndex[i][j]] : 0.0) + y[a] * w.d3[e];
  }
  return g;
}

// A node's share as a polynomial of delta, for a kernel f with derivatives F at the node's offset:
//   [cnt f + 1/2 D2f:M + 1/6 D3f:T] - [cnt Df + 1/2 D3f:M] . delta + 1/2 cnt D2f[delta, delta]
//   - 1/6 cnt D3f[delta, delta, delta]
// (sum e_i = -cnt delta, sum e_i e_i^T = M + cnt delta delta^T, sum e_i^(x3) = T - 3 sym(M delta) - cnt
// delta^(x3)); the constant is the node's multipole (given), m the scatter in units of h.
void add_polynomial(const Derivatives& f, double constant, double cnt, const double m[6],
                    double coef[kTerms]) {
  coef[0] += constant;
  for (int k = 0; k < 3; ++k) {
    double linear = cnt * f.d1[k];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) linear += 0.5 * f.d3[kThirdIndex[i][j][k]] * m[kScatterIndex[i][j]];
    coef[1 + k] -= linear;
  }
  for (int e = 0; e < 6; ++e) coef[4 + e] += (kScatterRow[e] == kScatterCol[e] ? 0.5 : 1.0) * cnt * f.d2[e];
  for (int e = 0; e < 10; ++e) coef[10 + e] -= multiplicity(e) / 6.0 * cnt * f.d3[e];
}

// Bounds on the sums of |terms| of a kernel's derivatives of order 0..3 along unit vectors, from
// the magnitudes of phi's (in s) at |y| = len: a[n] for phi, b[n] for y_a phi.
void term_sizes(const Multipole& p, double len, double a[4], double b[4]) {
  a[0] = std::abs(p.phi);
  a[1] = 2.0 * std::abs(p.phi1) * len;
  a[2] = 4.0 * std::abs(p.phi2) * len * len + 2.0 * std::abs(p.phi1);
  a[3] = 8.0 * std::abs(p.phi3) * len * len * len + 12.0 * std::abs(p.phi2) * len;
  b[0] = len * a[0];
  for (int n = 1; n < 4; ++n) b[n] = n * a[n - 1] + len * a[n];
}

}  // namespace

Multipole node_multipole(const IndexNode& nd, const double x[3], double k, double bias) {
  const double sk = std::sqrt(k);
  return kernels::multipole(static_cast<double>(nd.end - nd.begin), nd.scatter, nd.third, x, k, sk, bias,
                            nd.spread * sk);
}

BlockExpansion::Quartic BlockExpansion::Quartic::of(const IndexNode& nd, double k, double sk,
                                                    const Multipole& p) {
  Quartic q;
  q.s4 = nd.fourth * k * k;
  for (int a = 0; a < 3; ++a)
    q.t[a] =
        (nd.third[kThirdIndex[a][0][0]] + nd.third[kThirdIndex[a][1][1]] + nd.third[kThirdIndex[a][2][2]]) *
        k * sk;
  for (int e = 0; e < 6; ++e) q.m[e] = nd.scatter[e] * k;
  q.tr = p.tr;
  q.cnt = static_cast<double>(nd.end - nd.begin);
  q.abs3 = p.abs3;
  q.cnt_spread = q.cnt * nd.spread * sk;
  return q;
}

void BlockExpansion::Quartic::add(double kappa, const Quartic& node) {
  s4 += kappa * node.s4;
  for (int a = 0; a < 3; ++a) t[a] += kappa * node.t[a];
  for (int e = 0; e < 6; ++e) m[e] += kappa * node.m[e];
  tr += kappa * node.tr;
  cnt += kappa * node.cnt;
  abs3 += kappa * node.abs3;
  cnt_spread += kappa * node.cnt_spread;
}

double BlockExpansion::Quartic::at(const double delta[3], double dlen, double eta) const {
  // sum |a - delta|^4 = sum |a|^4 - 4 t . delta + 4 delta^T M delta + 2 |delta|^2 tr M + cnt |delta|^4 (t_a =
  // sum |a|^2 a), never above the bound with |t . delta| <= abs3 |delta| and delta^T M delta <= tr M
  // |delta|^2.
  double td = 0.0, dmd = 0.0;
  for (int e = 0; e < 6; ++e)
    dmd +=
        (kScatterRow[e] == kScatterCol[e] ? 1.0 : 2.0) * m[e] * delta[kScatterRow[e]] * delta[kScatterCol[e]];
  for (int a = 0; a < 3; ++a) td += t[a] * delta[a];
  const double d2 = dlen * dlen;
  const double bound = s4 + 4.0 * abs3 * dlen + 6.0 * tr * d2 + cnt * d2 * d2;
  const double exact = s4 - 4.0 * td + 4.0 * dmd + 2.0 * d2 * tr + cnt * d2 * d2;
  // The means' rounding eta shifts every e_i: |D_delta sum |e|^4| <= 4 sum (|a| + |delta| + eta)^3.
  const double dp = dlen + eta;
  const double shift = 4.0 * eta * (abs3 + 3.0 * dp * tr + 3.0 * dp * dp * cnt_spread + dp * dp * dp * cnt);
  return std::min(exact + 1e-12 * bound, bound * (1 + 1e-12)) + shift;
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
  const double tr = (nd.scatter[0] + nd.scatter[3] + nd.scatter[5]) * k,
               inv_rho6 = 1.0 / (rho2 * rho2 * rho2);
  return kernels::moment_remainder(inv_rho6 / std::sqrt(rho2), nd.fourth * k * k, nd.spread * inv_h_ * tr, tr,
                                   static_cast<double>(nd.end - nd.begin), half_diagonal_) < tolerance;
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
  // |computed mean - mean| and the offsets' rounding, units of h (as in engine/fast_path/fast_lsp.cpp).
  const double eta = 128.0 * kUnit * std::sqrt(offset2) * inv_h_;
  position_error_ = std::max(position_error_, eta);

  // The polynomials: the node's multipole at the box's centre, and its derivatives for the delta terms.
  const Multipole p = node_multipole(nd, y, k, 1.0);
  double m[6];
  for (int e = 0; e < 6; ++e) m[e] = nd.scatter[e] * k;
  const Derivatives w = weight_derivatives(y, p);
  add_polynomial(w, p.c0, cnt, m, c0_);
  for (int a = 0; a < 3; ++a) add_polynomial(moment_derivatives(w, y, a), p.c[a], cnt, m, c_[a]);

  // Sizes of the terms for |delta| <= D: each contraction with M or T is bounded through tr M and
  // spread tr M (which also bound their entries' rounding), with room for the sums over axes.
  const double len = std::sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]), tr = p.tr, abs3 = p.abs3;
  double a[4], b[4];
  term_sizes(p, len, a, b);
  const double sizes[2][4] = {{cnt * a[0] + 9.0 * tr * a[2] + 27.0 * abs3 * a[3],
                               3.0 * cnt * a[1] + 27.0 * tr * a[3], 9.0 * cnt * a[2], 27.0 * cnt * a[3]},
                              {cnt * b[0] + 9.0 * tr * b[2] + 27.0 * abs3 * b[3],
                               3.0 * cnt * b[1] + 27.0 * tr * b[3], 9.0 * cnt * b[2], 27.0 * cnt * b[3]}};
  for (int e = 0; e < 4; ++e) {
    size_c0_[e] += sizes[0][e];
    size_c_[e] += sizes[1][e];
  }

  // Fourth-order remainder (1/24) sup|D^4| sum |e_i|^4 at the box-to-box distance rho.
  const double rho2 = box_d2 * k, rho = std::sqrt(rho2), rho4 = rho2 * rho2, rho6 = rho4 * rho2;
  const Quartic node_quartic = Quartic::of(nd, k, inv_h_, p);
  rem_c0_.add(kernels::kFourthWeightTerm / (rho6 * rho2), node_quartic);
  rem_c_.add(kernels::kFourthMomentTerm / (rho6 * rho), node_quartic);
  // The means' rounding eta moves sum e_i by cnt eta: first order and its second-order cross terms,
  // and in the third order (1/2) sup|D^3| ((tr M + cnt D^2) eta + cnt D eta^2 + cnt eta^3 / 3).
  pad_c0_ += cnt * (4.0 / (rho4 * rho) * eta + 28.0 / rho6 * (eta * eta + 2.0 * eta * dmax));
  pad_c_ += cnt * (5.0 / rho4 * eta + 36.0 / (rho4 * rho) * (eta * eta + 2.0 * eta * dmax));
  const double third0 = kernels::kThirdDerivativeWeight / (rho6 * rho),
               third1 = kernels::kThirdDerivativeMoment / rho6;
  shift_c0_[0] += third0 * tr;
  shift_c0_[1] += third0 * cnt;
  shift_c_[0] += third1 * tr;
  shift_c_[1] += third1 * cnt;
  const double alpha_hi = 1.0 / (1.0 + rho4);
  for (int e = 0; e < 3; ++e) magnitude_[e] += alpha_hi * cnt * reach[e];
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
  const double eta = position_error_;
  const double rounding = (static_cast<double>(nodes_.size()) + 200.0) * 4.0 * kUnit;
  double mono[kTerms];
  monomials(delta, mono);
  auto shift = [&](const double s[2]) {
    return 0.5 * eta * (s[0] + s[1] * (dd + dlen * eta + eta * eta / 3.0));
  };

  double c0 = 0.0;
  for (int e = 0; e < kTerms; ++e) c0 += c0_[e] * mono[e];
  const double pad0 =
      rem_c0_.at(delta, dlen, eta) + pad_c0_ + shift(shift_c0_) + rounding * cubic(size_c0_, dlen);
  out.c0_lo = std::max(0.0, (c0 - pad0) * factor * (1 - 4 * kUnit));
  out.c0_hi = (c0 + pad0) * factor * (1 + 4 * kUnit);
  // The remainder and the means' rounding bound a vector's length (the ball); the evaluation's
  // rounding is per axis (the box).
  const double ball = rem_c_.at(delta, dlen, eta) + pad_c_ + shift(shift_c_),
               box = rounding * cubic(size_c_, dlen);
  out.c.ball = ball * h_ * factor * (1 + 4 * kUnit);
  for (int a = 0; a < 3; ++a) {
    double c = 0.0;
    for (int e = 0; e < kTerms; ++e) c += c_[a][e] * mono[e];
    const double mid = c * h_ * factor;
    out.c.mid[a] = mid;
    out.c.box[a] = box * h_ * factor * (1 + 4 * kUnit) + 4 * kUnit * std::abs(mid);
    out.magnitude[a] = magnitude_[a] * factor * (1 + 4 * kUnit);
  }
  return true;
}

}  // namespace lsproj
