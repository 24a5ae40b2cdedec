#include "ops/surface/least_squares.hpp"

#include "core/bspline_basis.hpp"
#include "engine/scheduler.hpp"

#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>

namespace lsproj {

void gauss_legendre(int n, std::vector<double>& nodes, std::vector<double>& weights) {
  nodes.assign(static_cast<std::size_t>(n), 0.0);
  weights.assign(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i < n; ++i) {
    // Newton on P_n from the Chebyshev-like guess; P_n and P_n' by the three-term recurrence.
    double x = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 1.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double pk = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = pk;
      }
      if (n == 1) p0 = 1.0, p1 = x;
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      const double step = p1 / dp;
      x -= step;
      if (std::abs(step) < 1e-15) break;
    }
    nodes[static_cast<std::size_t>(i)] = 0.5 * (1.0 - x);
    weights[static_cast<std::size_t>(i)] = 1.0 / ((1.0 - x * x) * dp * dp);  // 2/(..) on [-1, 1], halved
  }
}

namespace {

// The normal equations in band form: row r = i * count_v + j holds the entries of the controls
// (i + di, j + dj), |di| <= p, |dj| <= q, at column (di + p) * (2q + 1) + dj + q.
struct BandSystem {
  BandSystem(const BSplineSurface& s)
      : p(s.degree_u),
        q(s.degree_v),
        nu(s.count_u),
        nv(s.count_v),
        width(static_cast<std::size_t>((2 * p + 1) * (2 * q + 1))),
        band(nu * nv * width, 0.0),
        rhs(nu * nv, Vec3::Zero()) {}
  double& at(std::size_t i, std::size_t j, std::ptrdiff_t di, std::ptrdiff_t dj) {
    return band[(i * nv + j) * width + static_cast<std::size_t>((di + p) * (2 * q + 1) + dj + q)];
  }
  int p, q;
  std::size_t nu, nv, width;
  std::vector<double> band;
  std::vector<Vec3> rhs;
};

// Each sample's spans and non-zero basis values, computed once (degree + 1 values per sample).
struct SampleBasis {
  std::size_t pu, pv;  // values per sample in u and v
  std::vector<std::uint32_t> span_u, span_v;
  std::vector<double> nu, nv;
  const double* u_of(std::size_t k) const { return nu.data() + k * pu; }
  const double* v_of(std::size_t k) const { return nv.data() + k * pv; }
};

SampleBasis sample_basis(const BSplineSurface& s, const SurfaceSamples& x, const RunOptions& run) {
  const std::size_t n = x.size();
  SampleBasis b{
      static_cast<std::size_t>(s.degree_u) + 1, static_cast<std::size_t>(s.degree_v) + 1, {}, {}, {}, {}};
  b.span_u.resize(n);
  b.span_v.resize(n);
  b.nu.resize(n * b.pu);
  b.nv.resize(n * b.pv);
  for_each_block(n, run, [&](std::size_t begin, std::size_t end) {
    std::array<BasisRow, 3> d;
    for (std::size_t k = begin; k < end; ++k) {
      const std::size_t su = find_span(s.degree_u, s.knots_u, s.count_u, x.u[k]);
      basis_derivatives(s.degree_u, s.knots_u, su, x.u[k], 0, d);
      std::copy_n(d[0].begin(), b.pu, b.nu.begin() + static_cast<std::ptrdiff_t>(k * b.pu));
      const std::size_t sv = find_span(s.degree_v, s.knots_v, s.count_v, x.v[k]);
      basis_derivatives(s.degree_v, s.knots_v, sv, x.v[k], 0, d);
      std::copy_n(d[0].begin(), b.pv, b.nv.begin() + static_cast<std::ptrdiff_t>(k * b.pv));
      b.span_u[k] = static_cast<std::uint32_t>(su);
      b.span_v[k] = static_cast<std::uint32_t>(sv);
    }
  });
  return b;
}

// The data term: each task owns one row i of the control net and reads the samples of the spans
// that touch it, in sample order, so the sums do not depend on the thread count.
void add_data(BandSystem& sys, const SurfaceSamples& x, const SampleBasis& b, const RunOptions& run) {
  const auto p = static_cast<std::size_t>(sys.p), q = static_cast<std::size_t>(sys.q);
  std::vector<std::vector<std::size_t>> by_span(sys.nu);
  for (std::size_t k = 0; k < x.size(); ++k) by_span[b.span_u[k]].push_back(k);
  RunOptions rows = run;
  rows.block_size = 1;
  for_each_block(sys.nu, rows, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      for (std::size_t su = std::max(i, p); su <= std::min(i + p, sys.nu - 1); ++su) {
        const std::size_t a = i - (su - p);
        // Row (i, j0 + bb) of sample k: its column (c, d) sits at (c - a + p) (2q + 1) + d - bb + q.
        const std::size_t stride = 2 * q + 1;
        for (const std::size_t k : by_span[su]) {
          const std::size_t j0 = b.span_v[k] - q;
          double outer[kMaxSurfaceDegree + 1][kMaxSurfaceDegree + 1];
          const double *nu = b.u_of(k), *nv = b.v_of(k);
          for (std::size_t c = 0; c <= p; ++c)
            for (std::size_t d = 0; d <= q; ++d) outer[c][d] = nu[c] * nv[d];
          for (std::size_t bb = 0; bb <= q; ++bb) {
            const double wa = outer[a][bb];
            if (wa == 0.0) continue;
            const std::size_t row = i * sys.nv + j0 + bb;
            sys.rhs[row] += wa * x.x[k];
            double* band = sys.band.data() + row * sys.width + (p - a) * stride + (q - bb);
            for (std::size_t c = 0; c <= p; ++c, band += stride)
              for (std::size_t d = 0; d <= q; ++d) band[d] += wa * outer[c][d];
          }
        }
      }
  });
}

// The thin-plate term weight * E by Gauss quadrature over every knot cell (exact for these degrees).
void add_fairing(BandSystem& sys, const BSplineSurface& s, double weight) {
  if (!(weight > 0)) return;
  const auto p = static_cast<std::size_t>(s.degree_u), q = static_cast<std::size_t>(s.degree_v);
  const double hu = 1.0 / static_cast<double>(s.count_u - p), hv = 1.0 / static_cast<double>(s.count_v - q);
  std::vector<double> gx, gw;
  gauss_legendre(static_cast<int>(std::max(p, q)) + 1, gx, gw);
  std::array<BasisRow, 3> du, dv;
  for (std::size_t su = p; su < s.count_u; ++su)
    for (std::size_t sv = q; sv < s.count_v; ++sv) {
      const double u0 = s.knots_u[su], u1 = s.knots_u[su + 1], v0 = s.knots_v[sv], v1 = s.knots_v[sv + 1];
      if (!(u1 > u0) || !(v1 > v0)) continue;
      for (std::size_t gi = 0; gi < gx.size(); ++gi)
        for (std::size_t gj = 0; gj < gx.size(); ++gj) {
          basis_derivatives(s.degree_u, s.knots_u, su, u0 + gx[gi] * (u1 - u0), 2, du);
          basis_derivatives(s.degree_v, s.knots_v, sv, v0 + gx[gj] * (v1 - v0), 2, dv);
          // Derivatives scaled to the knot spacing; the area element over hu hv: E counts cells.
          const double w = weight * gw[gi] * gw[gj] * (u1 - u0) * (v1 - v0) / (hu * hv);
          for (std::size_t a = 0; a <= p; ++a)
            for (std::size_t b = 0; b <= q; ++b) {
              const double uu = du[2][a] * dv[0][b] * hu * hu, uv = du[1][a] * dv[1][b] * hu * hv,
                           vv = du[0][a] * dv[2][b] * hv * hv;
              for (std::size_t c = 0; c <= p; ++c)
                for (std::size_t d = 0; d <= q; ++d) {
                  const double uu2 = du[2][c] * dv[0][d] * hu * hu, uv2 = du[1][c] * dv[1][d] * hu * hv,
                               vv2 = du[0][c] * dv[2][d] * hv * hv;
                  sys.at(su - p + a, sv - q + b,
                         static_cast<std::ptrdiff_t>(c) - static_cast<std::ptrdiff_t>(a),
                         static_cast<std::ptrdiff_t>(d) - static_cast<std::ptrdiff_t>(b)) +=
                      w * (uu * uu2 + 2 * uv * uv2 + vv * vv2);
                }
            }
        }
    }
}

}  // namespace

void fit_controls(BSplineSurface& s, const SurfaceSamples& samples, double lambda, const RunOptions& run) {
  BandSystem sys(s);
  const std::size_t m = s.count_u * s.count_v;
  add_data(sys, samples, sample_basis(s, samples, run), run);
  add_fairing(sys, s, lambda * static_cast<double>(samples.size()) / static_cast<double>(m));
  // A ridge far below the data's scale: a control no sample and no fairing reaches stays defined.
  double trace = 0.0;
  for (std::size_t r = 0; r < m; ++r) trace += sys.band[r * sys.width + sys.width / 2];
  const double ridge = 1e-12 * std::max(trace / static_cast<double>(m), 1e-300);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(m * sys.width);
  const auto nu = static_cast<std::ptrdiff_t>(sys.nu), nv = static_cast<std::ptrdiff_t>(sys.nv);
  for (std::ptrdiff_t i = 0; i < nu; ++i)
    for (std::ptrdiff_t j = 0; j < nv; ++j)
      for (std::ptrdiff_t di = -sys.p; di <= sys.p; ++di)
        for (std::ptrdiff_t dj = -sys.q; dj <= sys.q; ++dj) {
          if (i + di < 0 || i + di >= nu || j + dj < 0 || j + dj >= nv) continue;
          double v = sys.at(static_cast<std::size_t>(i), static_cast<std::size_t>(j), di, dj);
          if (di == 0 && dj == 0) v += ridge;
          if (v != 0.0) t.emplace_back(i * nv + j, (i + di) * nv + j + dj, v);
        }
  Eigen::SparseMatrix<double> A(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
  A.setFromTriplets(t.begin(), t.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success)
    throw std::invalid_argument("the least-squares system of a " + std::to_string(s.count_u) + " x " +
                                std::to_string(s.count_v) + " control net is singular: too few points");
  Eigen::MatrixX3d b(static_cast<Eigen::Index>(m), 3);
  for (std::size_t r = 0; r < m; ++r) b.row(static_cast<Eigen::Index>(r)) = sys.rhs[r].transpose();
  const Eigen::MatrixX3d c = solver.solve(b);
  for (std::size_t r = 0; r < m; ++r) s.control[r] = c.row(static_cast<Eigen::Index>(r)).transpose();
  for (const Vec3& c3 : s.control)
    if (!c3.allFinite())
      throw std::invalid_argument(
          "the surface fit gave non-finite control points: too few points for the net");
}

}  // namespace lsproj
