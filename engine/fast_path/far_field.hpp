// The far field of a block of nearby queries as one local expansion: each node well separated from
// the block's box adds its third-order multipole, re-expanded about the box's centre, so a query
// gets the whole far field's bounds in O(1) instead of bounding every node.
#pragma once

#include "engine/index.hpp"
#include "kernels/multipole.hpp"
#include "kernels/weights.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace lsproj {

// A node's third-order multipole (kernels/multipole.hpp) at the offset x = (mean - q) / r of its
// mean from the query, k = 1 / r^2.
using Multipole = kernels::Multipole<double>;
Multipole node_multipole(const IndexNode& nd, const double x[3], double k, double bias);

// A set holding c = sum alpha_i (p_i - q): mid plus a box of half-widths box plus a ball of radius
// ball (the Taylor remainders bound a vector's length: kernels/far_field.hpp's rows).
struct MomentSet {
  double mid[3] = {0.0, 0.0, 0.0}, box[3] = {0.0, 0.0, 0.0}, ball = 0.0;
};

// What holds the exact shares of c0 (an interval) and of c of a node or a set of nodes, relative to
// the query, and a bound on sum alpha_i |p_i - q| per axis (the direct sums' rounding is measured against
// it).
struct FarFieldBounds {
  double c0_lo = 0.0, c0_hi = 0.0;
  MomentSet c;
  double magnitude[3] = {0.0, 0.0, 0.0};
};

// In units of h (the weights of spec Eq. 15, bias 1) and of delta = (q - centre) / h, the joined
// nodes' c0 and c are cubic polynomials of delta plus a remainder of fourth order: a node's points
// p_i = mu + a_i give y_i = (mu - centre) / h + e_i, e_i = a_i / h - delta, and the Taylor expansion
// of the kernel about (mu - centre) / h to third order in e_i sums, with sum a_i = 0,
// sum a_i a_i^T = M and sum a_i^(x3) = T, to terms in the node's count, mean, scatter and third
// moments; the remainder (1/24) sup|D^4| sum |e_i|^4 is a quartic in delta, from sum |a_i|^4 too.
class BlockExpansion {
 public:
  // Starts an empty expansion for queries inside the box [lo, hi], for the index's origin.
  void reset(const Vec3& lo, const Vec3& hi, double h, const Vec3& origin);

  // Whether a node at squared box-to-box distance box_d2 from the block may join: beyond 2h and
  // with a remainder in c below `tolerance` (units of h) for every query of the box.
  bool accepts(const IndexNode& nd, double box_d2, double tolerance) const;
  void add(const IndexNode& nd, std::uint32_t node, double box_d2);

  bool empty() const { return nodes_.empty(); }
  std::span<const std::uint32_t> nodes() const { return nodes_; }
  // Smallest squared distance from the box to a joined node: a query whose gathered ball reaches
  // it cannot use the expansion.
  double nearest_squared_distance() const { return nearest_d2_; }

  // Bounds of the joined nodes' shares for query q (inside the box), in the query's weight scale.
  // False when the scale is too extreme to rescale the expansion into (then bound node by node).
  bool bounds(const double q[3], const kernels::WeightScale& scale, FarFieldBounds& out) const;

  // The coefficients of a polynomial of delta up to degree 3: 1; x, y, z; the six products of two
  // axes (the scatter's order); the ten of three (the third moments' order).
  static constexpr int kTerms = 20;

 private:
  // A node's terms of sum |e_i|^4 and what pads them (units of h), or their sums over the joined
  // nodes weighted by kappa (the fourth-order constant times rho^-8 for c0, rho^-7 for c).
  struct Quartic {
    double s4 = 0.0, t[3] = {0.0, 0.0, 0.0}, m[6] = {}, tr = 0.0, cnt = 0.0, abs3 = 0.0, cnt_spread = 0.0;
    // A node's terms, with tr M and spread tr M as its multipole computed them.
    static Quartic of(const IndexNode& nd, double k, double sk, const Multipole& p);
    void add(double kappa, const Quartic& node);
    double at(const double delta[3], double dlen, double eta) const;  // bounds kappa sum |e_i|^4
  };

  double h_ = 1.0, inv_h_ = 1.0;
  Vec3 lo_ = Vec3::Zero(), hi_ = Vec3::Zero(), centre_ = Vec3::Zero(), origin_ = Vec3::Zero();
  double half_diagonal_ = 0.0;                  // |delta| <= this (units of h) for every query of the box
  double position_error_ = 0.0;                 // bound on the rounding of means and offsets (units of h)
  double c0_[kTerms] = {}, c_[3][kTerms] = {};  // c0 and c / h as polynomials of delta
  // Sums of |terms| as polynomials of |delta| (degree 0..3), for the evaluation's rounding.
  double size_c0_[4] = {}, size_c_[4] = {};
  Quartic rem_c0_, rem_c_;
  // The means' rounding: first and second order (pad_*), third order (shift_*: tr M, cnt terms).
  double pad_c0_ = 0.0, pad_c_ = 0.0;
  double shift_c0_[2] = {0.0, 0.0}, shift_c_[2] = {0.0, 0.0};
  double magnitude_[3] = {0.0, 0.0, 0.0};
  double nearest_d2_ = 0.0;
  std::vector<std::uint32_t> nodes_;
};

}  // namespace lsproj
