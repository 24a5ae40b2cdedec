// The far-node bounds for one instruction set (compiled with kernels/weights_isa.cpp, once per
// set, without contracted multiply-adds): a batch of nodes per SIMD register, each lane a node,
// with the same operations per lane as the scalar build, so every set gives the same bits.
#include "kernels/far_field.hpp"
#include "kernels/isa_unit.hpp"
#include "kernels/multipole.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#if LSPROJ_SIMD
#include <xsimd/xsimd.hpp>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#endif

namespace lsproj::kernels {

namespace {  // internal linkage: each instruction set's copies stay apart

constexpr double kUnit = std::numeric_limits<double>::epsilon();

// The same choice per lane in the scalar build and in every batch width.
#if LSPROJ_SIMD
using B = xsimd::batch<double>;
B max_of(const B& a, const B& b) {
  return xsimd::select(a < b, b, a);
}
B min_of(const B& a, const B& b) {
  return xsimd::select(b < a, b, a);
}
template <class M>
B select_of(const M& m, const B& a, const B& b) {
  return xsimd::select(m, a, b);
}
using I = xsimd::batch<std::int64_t>;
#else
double max_of(double a, double b) {
  return a < b ? b : a;
}
double min_of(double a, double b) {
  return b < a ? b : a;
}
double select_of(bool m, double a, double b) {
  return m ? a : b;
}
#endif

// A record's fields in one order: lo, hi, mean (3 each), count, scatter (6), third (10), fourth,
// spread, origin_reach. The batches gather them straight from the records, which hold exactly these
// doubles in this order.
constexpr int kInputs = 29;
static_assert(sizeof(NodeRecord) == kInputs * sizeof(double) &&
                  offsetof(NodeRecord, origin_reach) == 28 * sizeof(double),
              "a record is its fields, in order");
#if !LSPROJ_SIMD
void flatten(const NodeRecord& r, double* v, std::size_t stride) {
  for (int a = 0; a < 3; ++a) {
    v[a * stride] = r.lo[a];
    v[(3 + a) * stride] = r.hi[a];
    v[(6 + a) * stride] = r.mean[a];
  }
  v[9 * stride] = r.count;
  for (int e = 0; e < 6; ++e) v[(10 + e) * stride] = r.scatter[e];
  for (int e = 0; e < 10; ++e) v[(16 + e) * stride] = r.third[e];
  v[26 * stride] = r.fourth;
  v[27 * stride] = r.spread;
  v[28 * stride] = r.origin_reach;
}
#endif
#if LSPROJ_SIMD
// The kInputs fields of W records (at[l]: record l's offset in doubles), one register each. Gathers are
// slow (xsimd emulates them lane by lane), so with AVX-512 the records are loaded as rows, eight
// fields at a time, and transposed in three rounds of shuffles (the same values).
// v has room for kInputs rounded up to a multiple of 8 (the fields past kInputs are zeros).
constexpr int kLoaded = (kInputs + 7) / 8 * 8;
void load_fields(const double* base, const std::int64_t* at, B* v) {
#if defined(__AVX512F__)
  static_assert(B::size == 8, "AVX-512 batches of 8 doubles");
#pragma GCC unroll 4
  for (int first = 0; first < kInputs; first += 8) {
    const int count = std::min(8, kInputs - first);
    const auto mask = static_cast<__mmask8>((1u << count) - 1u);  // no read past a record's last field
    __m512d r[8], t[8], u[8], c[8];
    for (int l = 0; l < 8; ++l) r[l] = _mm512_maskz_loadu_pd(mask, base + at[l] + first);
    for (int l = 0; l < 8; l += 2) {  // fields 0, 2, 4, 6 and 1, 3, 5, 7 of records l, l + 1
      t[l] = _mm512_unpacklo_pd(r[l], r[l + 1]);
      t[l + 1] = _mm512_unpackhi_pd(r[l], r[l + 1]);
    }
    for (int h = 0; h < 8; h += 4) {  // records h .. h + 3: fields (0, 4), (2, 6), (1, 5), (3, 7)
      u[h] = _mm512_shuffle_f64x2(t[h], t[h + 2], 0x88);
      u[h + 1] = _mm512_shuffle_f64x2(t[h], t[h + 2], 0xDD);
      u[h + 2] = _mm512_shuffle_f64x2(t[h + 1], t[h + 3], 0x88);
      u[h + 3] = _mm512_shuffle_f64x2(t[h + 1], t[h + 3], 0xDD);
    }
    const int field[4][2] = {{0, 4}, {2, 6}, {1, 5}, {3, 7}};
    for (int g = 0; g < 4; ++g) {
      c[field[g][0]] = _mm512_shuffle_f64x2(u[g], u[g + 4], 0x88);
      c[field[g][1]] = _mm512_shuffle_f64x2(u[g], u[g + 4], 0xDD);
    }
    for (int f = 0; f < 8; ++f) v[first + f] = B(c[f]);  // whole blocks: a copy of fixed size
  }
#else
  alignas(64) std::int64_t index[B::size];
  std::copy(at, at + B::size, index);
  const I offsets = I::load_aligned(index);
  for (int j = 0; j < kInputs; ++j) v[j] = B::gather(base + j, offsets);
#endif
}
#endif

// The output columns: dmin2, c0_lo, c0_hi, c_mid (3), c_box (3), c_ball, magnitude (3).
constexpr int kOutputs = 13;
enum Output { kDmin2 = 0, kC0Lo = 1, kC0Hi = 2, kCMid = 3, kCBox = 6, kCBall = 9, kMagnitude = 10 };

// Where each field sits among a flattened record's kInputs values.
enum Field {
  kLo = 0,
  kHi = 3,
  kMean = 6,
  kCount = 9,
  kScatter = 10,
  kThird = 16,
  kFourth = 26,
  kSpread = 27,
  kOriginReach = 28
};

// What every node of one query shares.
struct QueryTerms {
  double q[3], qo[3];  // the query, and relative to the origin
  double q_offset;     // sum |q - origin| over axes
  double k, sk, r, bias;
  explicit QueryTerms(const FarQuery& f) {
    q_offset = 0.0;
    for (int a = 0; a < 3; ++a) {
      q[a] = f.q[a];
      qo[a] = f.q[a] - f.origin[a];
      q_offset += std::abs(qo[a]);
    }
    k = f.scale.inv_r2;
    sk = std::sqrt(k);
    r = 1.0 / sk;  // one division per reciprocal, products after: the pads absorb their few ulps
    bias = f.scale.bias;
  }
};

// One node's bounds (a lane of T). First order: every weight lies in [alpha(dmax), alpha(dmin)] (the
// kernel's rounding is monotone) and sum alpha_i (p_i - q) = mid sum (p_i - q) + sum (alpha_i - mid)(p_i -
// q). Third order, in units x = (p - q) / r: about the mean the first-order term vanishes, the second and
// third are exact from the scatter M and third moments T, and the remainder is at most (1/24) sup|D^4| sum
// |a_i|^4 at the box's distance rho (beyond the gathered ball, where kernels/weights.hpp's constants hold).
// The mean's rounding eta moves the expansion point: the terms it changes are padded (|D alpha| <= 4 rho^-5,
// |D (alpha x)| <= 5 rho^-4 in the first order, |D^2 alpha| <= 28 rho^-6, |D^2 (alpha x)| <= 36 rho^-5 in the
// second, the third-order constants times tr M eta in the third), and the remainder is taken for offsets a_i
// - eta.
template <class T>
[[gnu::always_inline]] inline void bound(const T* v, const QueryTerms& qt, T* out) {
  using std::abs;
  using std::sqrt;
  const T k(qt.k), sk(qt.sk), r(qt.r), bias(qt.bias), zero(0.0), one(1.0);
  const T* lo = v + kLo;
  const T* hi = v + kHi;
  const T* mean = v + kMean;
  const T& cnt = v[kCount];
  T dmin2 = zero, dmax2 = zero, reach[3];
  for (int a = 0; a < 3; ++a) {  // per axis in the order the weight kernels sum distances
    const T q(qt.q[a]);
    const T d = max_of(lo[a] - q, zero) + max_of(q - hi[a], zero);
    dmin2 = dmin2 + d * d;
    reach[a] = max_of(abs(lo[a] - q), abs(hi[a] - q));
    dmax2 = dmax2 + reach[a] * reach[a];
  }
  const T u_min = dmin2 * k, u_max = dmax2 * k;
  const T a_hi = one / (bias + u_min * u_min), a_lo = one / (bias + u_max * u_max);
  const T mid = (a_hi + a_lo) / T(2.0), half = (a_hi - a_lo) / T(2.0);
  const T mean_error =
      T(128.0 * kUnit) * (v[kOriginReach] + T(qt.q_offset));  // |computed mean - mean|, real units

  T x[3], first_mid[3], first_half[3], first2 = zero;
  for (int a = 0; a < 3; ++a) {
    const T rel = mean[a] - T(qt.qo[a]), sum = cnt * rel;  // mean - q, and sum (p_i - q)
    x[a] = rel * sk;
    first_half[a] =
        half * cnt * reach[a] + T(1e-9) * a_hi * (cnt * reach[a] + abs(sum)) + a_hi * cnt * mean_error;
    first_mid[a] = mid * sum;
    first2 = first2 + first_half[a] * first_half[a];
    out[kMagnitude + a] = a_hi * cnt * reach[a];
  }

  const T spread = v[kSpread] * sk, eta = mean_error * sk;
  const Multipole<T> p = multipole(cnt, v + kScatter, v + kThird, x, k, sk, bias, spread);
  const T inv_rho = one / sqrt(u_min), inv_rho2 = inv_rho * inv_rho, inv_rho4 = inv_rho2 * inv_rho2,
          inv_rho5 = inv_rho4 * inv_rho, inv_rho6 = inv_rho4 * inv_rho2, inv_rho7 = inv_rho6 * inv_rho;
  const T fourth = fourth_moment_bound(v[kFourth] * k * k, p.abs3, p.tr, cnt, eta);
  const T rounding(1e-12);
  const T shift0 = cnt * eta * (T(4.0) * inv_rho5 + T(14.0) * eta * inv_rho6) +
                   T(kThirdDerivativeWeight / 2.0) * inv_rho7 * p.tr * eta;
  const T pad0 = T(kFourthWeightTerm) * inv_rho4 * inv_rho4 * fourth + shift0 + rounding * p.c0_size;
  out[kDmin2] = dmin2;
  out[kC0Lo] = max_of(cnt * a_lo, p.c0 - pad0);
  out[kC0Hi] = min_of(cnt * a_hi, p.c0 + pad0);
  const T shift = cnt * eta * (T(5.0) * inv_rho4 + T(18.0) * eta * inv_rho5) +
                  T(kThirdDerivativeMoment / 2.0) * inv_rho6 * p.tr * eta;
  const T remainder = (T(kFourthMomentTerm) * inv_rho7 * fourth + shift) * r;
  // The first-order box where it lies inside the Taylor ball (its corners within the radius), else
  // the Taylor estimate with the remainder as the ball and its rounding as the box.
  const auto first = first2 < remainder * remainder;
  for (int a = 0; a < 3; ++a) {
    out[kCMid + a] = select_of(first, first_mid[a], p.c[a] * r);
    out[kCBox + a] = select_of(first, first_half[a], rounding * p.c_size[a] * r);
  }
  out[kCBall] = select_of(first, zero, remainder);
}

// The totals go into the 8 logical lanes of kernels/isa_unit.hpp (node k into lane k % 8).
// Output columns 1 .. 13 (c0_lo .. magnitude) summed over the bound rows.
NodeBoundTotals finish(const double (&lanes)[kOutputs][kLanes], double count) {
  NodeBoundTotals t;
  double* field[kOutputs - 1] = {&t.c0_lo,    &t.c0_hi,        &t.c_mid[0],     &t.c_mid[1],
                                 &t.c_mid[2], &t.c_box[0],     &t.c_box[1],     &t.c_box[2],
                                 &t.c_ball,   &t.magnitude[0], &t.magnitude[1], &t.magnitude[2]};
  for (int j = 1; j < kOutputs; ++j) *field[j - 1] = lane_sum(lanes[j]);
  t.count = static_cast<std::size_t>(count);
  return t;
}

NodeBoundTotals bounds_of_nodes(std::span<const NodeRecord> records, std::span<const std::uint32_t> nodes,
                                const FarQuery& query, double r2, const NodeBoundColumns& o) {
  const QueryTerms qt(query);
  double* out[kOutputs] = {o.dmin2,        o.c0_lo,        o.c0_hi,       o.c_mid[0], o.c_mid[1],
                           o.c_mid[2],     o.c_box[0],     o.c_box[1],    o.c_box[2], o.c_ball,
                           o.magnitude[0], o.magnitude[1], o.magnitude[2]};
  alignas(64) double lanes[kOutputs][kLanes];  // rows 1 .. 13 written whole below (no memset per call)
  double count = 0.0;
#if LSPROJ_SIMD
  // Each field of W records in one register (load_fields): records are kInputs doubles apart.
  constexpr std::size_t W = B::size, K = kLanes / W;
  static_assert(I::size == W && kLanes % W == 0, "one index per lane, whole batches per 8 lanes");
  const double* base = &records.data()->lo[0];
  alignas(64) std::int64_t at[W];
  alignas(64) double lane_index[W];
  for (std::size_t l = 0; l < W; ++l) lane_index[l] = static_cast<double>(l);
  const B lane = B::load_aligned(lane_index), radius2(r2), zero(0.0), one(1.0);
  B acc[K][kOutputs], counted(0.0);
  for (auto& a : acc)
    for (auto& v : a) v = zero;
  for (std::size_t i = 0; i < nodes.size(); i += W) {
    const std::size_t n = std::min(W, nodes.size() - i);
    for (std::size_t l = 0; l < W; ++l)  // lanes past the end repeat the last node
      at[l] = static_cast<std::int64_t>(nodes[i + std::min(l, n - 1)]) * kInputs;
    B v[kLoaded], r[kOutputs];
    load_fields(base, at, v);
    bound(v, qt, r);
    for (int j = 0; j < kOutputs; ++j)
      r[j].store_unaligned(out[j] + i);  // whole batches: the columns have room
    const auto bounded = (r[0] > radius2) & (lane < B(static_cast<double>(n)));
    B* a = acc[(i / W) % K];
    for (int j = 1; j < kOutputs; ++j) a[j] += xsimd::select(bounded, r[j], zero);
    counted += xsimd::select(bounded, one, zero);
  }
  for (std::size_t k = 0; k < K; ++k)
    for (int j = 1; j < kOutputs; ++j) acc[k][j].store_aligned(&lanes[j][k * W]);
  alignas(64) double counts[W];
  counted.store_aligned(counts);
  for (double c : counts) count += c;
#else
  for (auto& row : lanes)
    for (double& l : row) l = 0.0;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    double v[kInputs], r[kOutputs];
    flatten(records[nodes[i]], v, 1);
    bound(v, qt, r);
    for (int j = 0; j < kOutputs; ++j) out[j][i] = r[j];
    const bool bounded = r[0] > r2;
    for (int j = 1; j < kOutputs; ++j) lanes[j][i % kLanes] += bounded ? r[j] : 0.0;
    count += bounded ? 1.0 : 0.0;
  }
#endif
  return finish(lanes, count);
}

}  // namespace

NodeBoundTotals LSPROJ_CONCAT(far_node_bounds_, LSPROJ_ISA_NAME)(std::span<const NodeRecord> records,
                                                                 std::span<const std::uint32_t> nodes,
                                                                 const FarQuery& query, double r2,
                                                                 const NodeBoundColumns& out) {
  return bounds_of_nodes(records, nodes, query, r2, out);
}

}  // namespace lsproj::kernels
