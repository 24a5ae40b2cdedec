// The kernels for one instruction set: compiled once per set, with LSPROJ_ISA_NAME naming it and
// the compiler flags choosing xsimd's batch width (2, 4 or 8 doubles; the scalar loops without
// LSPROJ_SIMD). Every width sums in the same 8 logical lanes (element i into lane i % 8, lanes
// combined in one fixed tree, then the tail in order), and the file is compiled without contracted
// multiply-adds, so every instruction set and the scalar build give the same bits.
#include "kernels/isa.hpp"
#include "kernels/isa_unit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#if LSPROJ_SIMD
#include <xsimd/xsimd.hpp>
#endif
#if LSPROJ_SIMD && (defined(__AVX512F__) || defined(__AVX2__))
#include <immintrin.h>  // compress and permute, which xsimd 8 does not wrap
#endif

namespace lsproj::kernels {

namespace this_isa {
namespace {  // internal linkage: each instruction set's copies stay apart

#if LSPROJ_SIMD
using B = xsimd::batch<double>;
constexpr std::size_t W = B::size;
static_assert(kLanes % W == 0, "the logical lanes must be whole batches");
constexpr std::size_t K = kLanes / W;  // batches per 8 logical lanes
#endif

double max_of(double a, double b) {
  return a < b ? b : a;
}

double weight_of(double dx, double dy, double dz, WeightScale s) {
  const double u = (dx * dx + dy * dy + dz * dz) * s.inv_r2;
  return 1.0 / (s.bias + u * u);
}

// The strict comparisons keep each lane's first entry of its least distance, and the lanes' minimum
// the least index among those equal to the least distance: the first of equals in any width.
Nearest nearest_entry(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                      const double* q) {
  Nearest best{std::numeric_limits<double>::infinity(), x.size()};
  std::size_t i = 0;
#if LSPROJ_SIMD
  if (x.size() >= W) {
    alignas(64) double lanes[W], at[W];
    for (std::size_t k = 0; k < W; ++k) at[k] = static_cast<double>(k);
    B vbest(best.d2), vat(std::numeric_limits<double>::infinity()), index = B::load_aligned(at);
    const B qx(q[0]), qy(q[1]), qz(q[2]), step(static_cast<double>(W));
    for (; i + W <= x.size(); i += W, index += step) {
      const B dx = B::load_unaligned(x.data() + i) - qx, dy = B::load_unaligned(y.data() + i) - qy,
              dz = B::load_unaligned(z.data() + i) - qz;
      const B d2 = dx * dx + dy * dy + dz * dz;
      const auto closer = d2 < vbest;
      vbest = xsimd::select(closer, d2, vbest);
      vat = xsimd::select(closer, index, vat);
    }
    vbest.store_aligned(lanes);
    vat.store_aligned(at);
    double first = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < W; ++k) {
      if (lanes[k] < best.d2)
        best.d2 = lanes[k], first = at[k];
      else if (lanes[k] == best.d2 && at[k] < first)
        first = at[k];
    }
    if (first < static_cast<double>(x.size())) best.index = static_cast<std::size_t>(first);
  }
#endif
  for (; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 < best.d2) best.d2 = d2, best.index = i;
  }
  if (best.index == x.size() && !x.empty()) best.index = 0;  // no finite distance: the first entry
  return best;
}

// Counts are sums of ones in doubles: exact below 2^53 entries.
WeightCounts count_weights(std::span<const double> alpha, double at_least, double above) {
  std::size_t i = 0;
  WeightCounts c;
#if LSPROJ_SIMD
  if (alpha.size() >= W) {
    const B lo(at_least), hi(above), one(1.0), zero(0.0);
    B n_lo(0.0), n_hi(0.0);
    for (; i + W <= alpha.size(); i += W) {
      const B a = B::load_unaligned(alpha.data() + i);
      n_lo += xsimd::select(a >= lo, one, zero);
      n_hi += xsimd::select(a > hi, one, zero);
    }
    alignas(64) double lanes_lo[W], lanes_hi[W];
    n_lo.store_aligned(lanes_lo);
    n_hi.store_aligned(lanes_hi);
    for (std::size_t k = 0; k < W; ++k) {
      c.at_least += static_cast<std::size_t>(lanes_lo[k]);
      c.above += static_cast<std::size_t>(lanes_hi[k]);
    }
  }
#endif
  for (; i < alpha.size(); ++i) {
    c.at_least += alpha[i] >= at_least;
    c.above += alpha[i] > above;
  }
  return c;
}

void inverse_quartic_weights(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                             const double* q, WeightScale scale, std::span<double> alpha) {
  std::size_t i = 0;
#if LSPROJ_SIMD
  const B qx(q[0]), qy(q[1]), qz(q[2]), g(scale.inv_r2), bias(scale.bias), one(1.0);
  for (; i + W <= x.size(); i += W) {
    const B dx = B::load_unaligned(x.data() + i) - qx, dy = B::load_unaligned(y.data() + i) - qy,
            dz = B::load_unaligned(z.data() + i) - qz;
    const B u = (dx * dx + dy * dy + dz * dz) * g;
    (one / (bias + u * u)).store_unaligned(alpha.data() + i);
  }
#endif
  for (; i < x.size(); ++i) alpha[i] = weight_of(x[i] - q[0], y[i] - q[1], z[i] - q[2], scale);
}

// Sums of the 8 logical lanes; `weigh(j, dx, dy, dz)` gives element j's weight.
struct Lanes {
  alignas(64) double c0[kLanes] = {}, cx[kLanes] = {}, cy[kLanes] = {}, cz[kLanes] = {}, amax[kLanes] = {};
  Moments finish() const {
    Moments m{lane_sum(c0), lane_sum(cx), lane_sum(cy), lane_sum(cz), 0.0};
    for (double v : amax) m.alpha_max = max_of(m.alpha_max, v);
    return m;
  }
};

void add_tail(Moments& m, double a, double dx, double dy, double dz) {
  m.c0 += a;
  m.cx += a * dx;
  m.cy += a * dy;
  m.cz += a * dz;
  m.alpha_max = max_of(m.alpha_max, a);
}

template <bool kGiven>
Moments moments(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                const double* alpha, const double* q, WeightScale scale, double* out = nullptr) {
  Lanes lanes;
  const std::size_t whole = x.size() / kLanes * kLanes;
  std::size_t i = 0;
#if LSPROJ_SIMD
  {
    const B qx(q[0]), qy(q[1]), qz(q[2]), g(scale.inv_r2), bias(scale.bias), one(1.0);
    B c0[K], cx[K], cy[K], cz[K], amax[K];
    for (std::size_t k = 0; k < K; ++k) c0[k] = cx[k] = cy[k] = cz[k] = amax[k] = B(0.0);
    for (; i < whole; i += kLanes) {
      for (std::size_t k = 0; k < K; ++k) {
        const std::size_t at = i + k * W;
        const B dx = B::load_unaligned(x.data() + at) - qx, dy = B::load_unaligned(y.data() + at) - qy,
                dz = B::load_unaligned(z.data() + at) - qz;
        B a;
        if constexpr (kGiven) {
          a = B::load_unaligned(alpha + at);
        } else {
          const B u = (dx * dx + dy * dy + dz * dz) * g;
          a = one / (bias + u * u);
          if (out) a.store_unaligned(out + at);
        }
        c0[k] += a;
        cx[k] += a * dx;
        cy[k] += a * dy;
        cz[k] += a * dz;
        if constexpr (kGiven) amax[k] = xsimd::max(amax[k], a);
      }
    }
    for (std::size_t k = 0; k < K; ++k) {
      c0[k].store_aligned(lanes.c0 + k * W);
      cx[k].store_aligned(lanes.cx + k * W);
      cy[k].store_aligned(lanes.cy + k * W);
      cz[k].store_aligned(lanes.cz + k * W);
      amax[k].store_aligned(lanes.amax + k * W);
    }
  }
#else
  for (; i < whole; i += kLanes) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const double dx = x[i + l] - q[0], dy = y[i + l] - q[1], dz = z[i + l] - q[2];
      const double a = kGiven ? alpha[i + l] : weight_of(dx, dy, dz, scale);
      if (!kGiven && out) out[i + l] = a;
      lanes.c0[l] += a;
      lanes.cx[l] += a * dx;
      lanes.cy[l] += a * dy;
      lanes.cz[l] += a * dz;
      if (kGiven) lanes.amax[l] = max_of(lanes.amax[l], a);
    }
  }
#endif
  Moments m = lanes.finish();
  for (; i < x.size(); ++i) {
    const double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
    const double a = kGiven ? alpha[i] : weight_of(dx, dy, dz, scale);
    if (!kGiven && out) out[i] = a;
    add_tail(m, a, dx, dy, dz);
  }
  if constexpr (!kGiven) m.alpha_max = 0.0;  // not needed by its callers: one operation less per element
  return m;
}

Moments weighted_moments(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                         std::span<const double> alpha, const double* q) {
  return moments<true>(x, y, z, alpha.data(), q, WeightScale{});
}

Moments weighted_moments_at(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            const double* q, WeightScale scale, std::span<double> alpha) {
  return moments<false>(x, y, z, nullptr, q, scale, alpha.empty() ? nullptr : alpha.data());
}

// The 16 logical lanes of single_moments' totals, converted exactly and combined in one fixed tree.
// Inlined, so that no out-of-line return leaves the vector registers' upper halves dirty (without
// vzeroupper the SSE code after it slows down; docs/fast-path.md: tuning).
[[gnu::always_inline]] inline double single_lane_sum(const float* v) {
  double d[kSingleLanes];
  for (std::size_t l = 0; l < kSingleLanes; ++l) d[l] = static_cast<double>(v[l]);
  return lane_sum(d) + lane_sum(d + kLanes);
}

// Whether leaf l is summed, and if so its offset from the query in float (scaled); the leaf's reach
// and extent ratio go into the result. The same scalar operations on every set.
[[gnu::always_inline]] inline bool single_leaf_terms(const SingleLeaf& l, const SingleQuery& sq,
                                                     SingleResult& r, float a[3]) {
  double dmin2 = 0.0, reach[3], reach2 = 0.0;
  for (int k = 0; k < 3; ++k) {  // box_min_squared_distance's operations, in its order
    const double q = sq.q[k];
    const double d = q < l.lo[k] ? l.lo[k] - q : q > l.hi[k] ? q - l.hi[k] : 0.0;
    dmin2 += d * d;
    reach[k] = max_of(std::abs(l.lo[k] - q), std::abs(l.hi[k] - q));
    reach2 += reach[k] * reach[k];
  }
  const double s = sq.column_scale;
  if (!(dmin2 > sq.r2 && reach2 * sq.scale.inv_r2 <= 1e18 && reach2 * s * s <= 1e30)) return false;
  r.ratio2 = max_of(r.ratio2, l.extent2 / dmin2);
  for (int k = 0; k < 3; ++k) {
    r.reach[k] = max_of(r.reach[k], reach[k]);
    a[k] = static_cast<float>((l.anchor[k] - sq.q[k]) * s);
  }
  return true;
}

SingleResult single_moments(std::span<const float> x, std::span<const float> y, std::span<const float> z,
                            std::size_t length, std::span<const SingleLeaf> leaves, const SingleQuery& sq,
                            std::span<std::uint32_t> summed, std::span<std::uint32_t> others) {
  SingleResult r;
  alignas(64) float t0[kSingleLanes] = {}, tx[kSingleLanes] = {}, ty[kSingleLanes] = {},
                    tz[kSingleLanes] = {};
#if LSPROJ_SIMD
  using F = xsimd::batch<float>;
  constexpr std::size_t WF = F::size, KF = kSingleLanes / WF;
  static_assert(kSingleLanes % WF == 0, "the logical lanes must be whole batches");
  const F g(sq.inv_r2), b(sq.bias), one(1.0f);
  F T0[KF], TX[KF], TY[KF], TZ[KF];
  for (std::size_t k = 0; k < KF; ++k) T0[k] = TX[k] = TY[k] = TZ[k] = F(0.0f);
#endif
  for (const SingleLeaf& leaf : leaves) {
    float a[3];
    if (!single_leaf_terms(leaf, sq, r, a)) {
      others[r.others++] = leaf.node;
      continue;
    }
    summed[r.summed++] = leaf.node;
#if LSPROJ_SIMD
    const F ax(a[0]), ay(a[1]), az(a[2]);
    F l0[KF], lx[KF], ly[KF], lz[KF];
    for (std::size_t k = 0; k < KF; ++k) l0[k] = lx[k] = ly[k] = lz[k] = F(0.0f);
    for (std::size_t i = leaf.begin; i < leaf.begin + length; i += kSingleLanes) {
      for (std::size_t k = 0; k < KF; ++k) {
        const std::size_t at = i + k * WF;
        const F dx = F::load_unaligned(x.data() + at) + ax, dy = F::load_unaligned(y.data() + at) + ay,
                dz = F::load_unaligned(z.data() + at) + az;
        const F u = (dx * dx + dy * dy + dz * dz) * g;
        const F w = one / (b + u * u);
        l0[k] += w;
        lx[k] += w * dx;
        ly[k] += w * dy;
        lz[k] += w * dz;
      }
    }
    for (std::size_t k = 0; k < KF; ++k) {
      T0[k] += l0[k];
      TX[k] += lx[k];
      TY[k] += ly[k];
      TZ[k] += lz[k];
    }
#else
    float l0[kSingleLanes] = {}, lx[kSingleLanes] = {}, ly[kSingleLanes] = {}, lz[kSingleLanes] = {};
    for (std::size_t i = leaf.begin; i < leaf.begin + length; i += kSingleLanes) {
      for (std::size_t l = 0; l < kSingleLanes; ++l) {
        const float dx = x[i + l] + a[0], dy = y[i + l] + a[1], dz = z[i + l] + a[2];
        const float u = (dx * dx + dy * dy + dz * dz) * sq.inv_r2;
        const float w = 1.0f / (sq.bias + u * u);
        l0[l] += w;
        lx[l] += w * dx;
        ly[l] += w * dy;
        lz[l] += w * dz;
      }
    }
    for (std::size_t l = 0; l < kSingleLanes; ++l) {
      t0[l] += l0[l];
      tx[l] += lx[l];
      ty[l] += ly[l];
      tz[l] += lz[l];
    }
#endif
  }
#if LSPROJ_SIMD
  for (std::size_t k = 0; k < KF; ++k) {
    T0[k].store_aligned(t0 + k * WF);
    TX[k].store_aligned(tx + k * WF);
    TY[k].store_aligned(ty + k * WF);
    TZ[k].store_aligned(tz + k * WF);
  }
#endif
  r.m = {single_lane_sum(t0), single_lane_sum(tx), single_lane_sum(ty), single_lane_sum(tz), 0.0};
  return r;
}

// Compaction in batches (kernels/weights.hpp): each batch's mask is taken from the key once, and
// every column's kept entries are moved to the batch's front and stored whole at the output's
// front; n <= i, so the stores stay within the entries read so far (the key's too). Batches run
// while every output has room for a whole one; the scalar loop ends the rest, and stops where the
// outputs are full (they hold every kept entry, so none is left).
#if LSPROJ_SIMD && defined(__AVX512F__)
constexpr std::size_t kKeepBatch = 8;
using KeepMask = __mmask8;

KeepMask in_range(const double* key, double lo, double hi) {
  const __m512d k = _mm512_loadu_pd(key);
  return _mm512_mask_cmp_pd_mask(_mm512_cmp_pd_mask(k, _mm512_set1_pd(lo), _CMP_GE_OQ), k, _mm512_set1_pd(hi),
                                 _CMP_LT_OQ);
}

void keep_batch(KeepMask in, const double* values, double* out) {
  _mm512_storeu_pd(out, _mm512_maskz_compress_pd(in, _mm512_loadu_pd(values)));
}

// Positions at[i], or first + i where at is null.
void keep_positions_batch(KeepMask in, const std::uint32_t* at, std::uint32_t first, std::uint32_t* out) {
  const __m256i p = at ? _mm256_loadu_si256(reinterpret_cast<const __m256i*>(at))
                       : _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(first)),
                                          _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  const __m512i kept = _mm512_maskz_compress_epi32(in, _mm512_castsi256_si512(p));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), _mm512_castsi512_si256(kept));
}
#elif LSPROJ_SIMD && defined(__AVX2__)
constexpr std::size_t kKeepBatch = 4;
using KeepMask = int;

// For each mask of 4 entries, the 32-bit lanes that move its kept entries to the front: two lanes a
// double, one a position.
struct KeepLanes {
  std::int32_t doubles[16][8], positions[16][8];
};
constexpr KeepLanes keep_lanes() {
  KeepLanes t{};
  for (int m = 0; m < 16; ++m)
    for (int b = 0, n = 0; b < 4; ++b)
      if (m >> b & 1) {
        t.doubles[m][2 * n] = 2 * b;
        t.doubles[m][2 * n + 1] = 2 * b + 1;
        t.positions[m][n++] = b;
      }
  return t;
}
constexpr KeepLanes kKeepLanes = keep_lanes();

KeepMask in_range(const double* key, double lo, double hi) {
  const __m256d k = _mm256_loadu_pd(key);
  return _mm256_movemask_pd(_mm256_and_pd(_mm256_cmp_pd(k, _mm256_set1_pd(lo), _CMP_GE_OQ),
                                          _mm256_cmp_pd(k, _mm256_set1_pd(hi), _CMP_LT_OQ)));
}

void keep_batch(KeepMask in, const double* values, double* out) {
  const __m256i lanes = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kKeepLanes.doubles[in]));
  _mm256_storeu_pd(
      out, _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(_mm256_loadu_pd(values)), lanes)));
}

void keep_positions_batch(KeepMask in, const std::uint32_t* at, std::uint32_t first, std::uint32_t* out) {
  const __m128i p = at ? _mm_loadu_si128(reinterpret_cast<const __m128i*>(at))
                       : _mm_add_epi32(_mm_set1_epi32(static_cast<int>(first)), _mm_setr_epi32(0, 1, 2, 3));
  const __m256i lanes = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kKeepLanes.positions[in]));
  const __m256i kept = _mm256_permutevar8x32_epi32(_mm256_castsi128_si256(p), lanes);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm256_castsi256_si128(kept));
}
#endif  // otherwise the scalar loops alone

// The compaction of kColumns columns (a count known when compiled, so the columns' loops unroll),
// or of `columns.size()` where kColumns is 0.
template <std::size_t kColumns>
std::size_t keep_rows(std::span<const double> key, double lo, double hi, std::span<const KeptColumn> columns,
                      const KeptPositions& positions) {
  const std::size_t count = kColumns ? kColumns : columns.size();
  const KeptColumn* c = columns.data();
  std::size_t i = 0, n = 0, room = positions.out.empty() ? key.size() : positions.out.size();
  for (std::size_t j = 0; j < count; ++j) room = std::min(room, c[j].out.size());
  const std::uint32_t* at = positions.at.empty() ? nullptr : positions.at.data();
  const bool with_positions = !positions.out.empty();
#if LSPROJ_SIMD && (defined(__AVX512F__) || defined(__AVX2__))
  for (; i + kKeepBatch <= key.size() && n + kKeepBatch <= room; i += kKeepBatch) {
    const KeepMask in = in_range(key.data() + i, lo, hi);
    for (std::size_t j = 0; j < count; ++j) keep_batch(in, c[j].in.data() + i, c[j].out.data() + n);
    if (with_positions)
      keep_positions_batch(in, at ? at + i : nullptr, positions.first + static_cast<std::uint32_t>(i),
                           positions.out.data() + n);
    n += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(in)));
  }
#endif
  for (; i < key.size() && n < room; ++i) {  // no branch: an entry outside is overwritten by the next
    const bool kept = (key[i] >= lo) & (key[i] < hi);  // before the key itself may be overwritten
    for (std::size_t j = 0; j < count; ++j) c[j].out[n] = c[j].in[i];
    if (with_positions) positions.out[n] = at ? at[i] : positions.first + static_cast<std::uint32_t>(i);
    n += kept;
  }
  return n;
}

std::size_t keep_rows_in_range(std::span<const double> key, double lo, double hi,
                               std::span<const KeptColumn> columns, const KeptPositions& positions) {
  switch (columns.size()) {  // the engine's counts: a column, a set's four, and its factors
    case 1:
      return keep_rows<1>(key, lo, hi, columns, positions);
    case 4:
      return keep_rows<4>(key, lo, hi, columns, positions);
    case 5:
      return keep_rows<5>(key, lo, hi, columns, positions);
    default:
      return keep_rows<0>(key, lo, hi, columns, positions);
  }
}

}  // namespace
}  // namespace this_isa

KernelTable LSPROJ_CONCAT(kernel_table_, LSPROJ_ISA_NAME)() {
  return {LSPROJ_STRING(LSPROJ_ISA_NAME),
          &this_isa::nearest_entry,
          &this_isa::inverse_quartic_weights,
          &this_isa::weighted_moments,
          &this_isa::weighted_moments_at,
          &this_isa::single_moments,
          &LSPROJ_CONCAT(far_node_bounds_, LSPROJ_ISA_NAME),
          &this_isa::count_weights,
          &this_isa::keep_rows_in_range,
          LSPROJ_CONCAT(fit_sums_table_, LSPROJ_ISA_NAME)()};
}

}  // namespace lsproj::kernels
