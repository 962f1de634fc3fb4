// Integer dot products and the fast error/update formulas of the fixed-point tracker (unpacked reference and
// the packed tables with scalar, SSE2 and NEON kernels).
#include "facecap/tracker/internal/fixed_dot.hpp"

#include <array>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>


#if defined(__aarch64__)
#include <arm_neon.h>
#elif defined(__SSE2__)
#include <immintrin.h>
#endif

namespace facecap::tracker::internal {

std::int64_t dot_i16_scalar(const std::int16_t* a, const std::int16_t* b, int n) {
    std::int64_t s = 0;
    for (int i = 0; i < n; ++i) s += static_cast<std::int32_t>(a[i]) * b[i];
    return s;
}

std::int64_t dot_i16(const std::int16_t* a, const std::int16_t* b, int n) {
#if defined(__aarch64__)
    // 8 products per step into int32 lanes, widened into int64 every step (no overflow for any n).
    int64x2_t acc = vdupq_n_s64(0);
    int i = 0;
    for (; i + 8 <= n; i += 8) {
        const int16x8_t va = vld1q_s16(a + i), vb = vld1q_s16(b + i);
        int32x4_t p = vmull_s16(vget_low_s16(va), vget_low_s16(vb));
        p = vmlal_s16(p, vget_high_s16(va), vget_high_s16(vb));  // |p| <= 2 * 2^30: fits int32
        acc = vpadalq_s32(acc, p);
    }
    std::int64_t s = vgetq_lane_s64(acc, 0) + vgetq_lane_s64(acc, 1);
    for (; i < n; ++i) s += static_cast<std::int32_t>(a[i]) * b[i];
    return s;
#else
    return dot_i16_scalar(a, b, n);
#endif
}

namespace {

struct DcStats {
    std::int64_t sum = 0;
    std::int64_t mean = 0;
    double c = 0;      // exact mean - rounded mean
    double norm2 = 0;  // ||j - mean||^2
};

DcStats centre(const std::int16_t* samples, std::int16_t* centred, int n) {
    DcStats s;
    for (int i = 0; i < n; ++i) s.sum += samples[i];
    s.mean = (s.sum + n / 2) / n;  // samples are non-negative
    std::int64_t sq = 0;
    for (int i = 0; i < n; ++i) {
        const std::int32_t d = samples[i] - static_cast<std::int32_t>(s.mean);
        centred[i] = static_cast<std::int16_t>(d);
        sq += static_cast<std::int64_t>(d) * d;
    }
    s.c = static_cast<double>(s.sum - s.mean * n) / n;
    s.norm2 = static_cast<double>(sq) - n * s.c * s.c;
    return s;
}

}  // namespace

double fast_error_and_update(const QuantizedView& q, double cx, const std::int16_t* samples,
                             std::int16_t* centred, double* dp) {
    const int n = q.pixels;
    const DcStats s = centre(samples, centred, n);
    for (int k = 0; k < q.params; ++k) dp[k] = 0;
    if (!(s.norm2 > 1e-6)) return std::numeric_limits<double>::infinity();
    const double inv = 1.0 / std::sqrt(s.norm2);
    // w . (j - mean) = scale * (q_w . d - c * sum(q_w)) for every table row w.
    auto project = [&](const QuantizedRows& t, int row) {
        const std::int64_t dot = dot_i16(t.row(row), centred, n);
        return t.scale[static_cast<std::size_t>(row)] *
               (static_cast<double>(dot) - s.c * static_cast<double>(t.sums[static_cast<std::size_t>(row)]));
    };
    double err = 1.0 - 2.0 * inv * project(q.mean, 0) + q.mean_sq;  // ||j' - x-bar||^2
    for (int k = 0; k < q.modes; ++k) {
        const double xi = inv * project(q.modes_q, k) - q.xt_mean[static_cast<std::size_t>(k)];
        err -= xi * xi;
    }
    for (int k = 0; k < q.params; ++k)
        dp[k] = inv * project(q.update, k) - q.u_mean[static_cast<std::size_t>(k)];
    return cx * (err > 0 ? err : 0.0);
}

double direct_error(const QuantizedView& q, double cx, const std::int16_t* samples) {
    const int n = q.pixels;
    std::vector<double> j(static_cast<std::size_t>(n));
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += samples[i];
    const double mean = sum / n;
    double sq = 0;
    for (int i = 0; i < n; ++i) sq += (samples[i] - mean) * (samples[i] - mean);
    if (!(sq > 1e-6)) return std::numeric_limits<double>::infinity();
    const double inv = 1.0 / std::sqrt(sq);
    std::vector<double> d(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
        d[static_cast<std::size_t>(i)] = (samples[i] - mean) * inv - q.mean.row(0)[i] * q.mean.scale[0];
    std::vector<double> r = d;
    for (int k = 0; k < q.modes; ++k) {
        const std::int16_t* x = q.modes_q.row(k);
        const double sc = q.modes_q.scale[static_cast<std::size_t>(k)];
        double xi = 0;
        for (int i = 0; i < n; ++i) xi += x[i] * sc * d[static_cast<std::size_t>(i)];
        for (int i = 0; i < n; ++i) r[static_cast<std::size_t>(i)] -= xi * x[i] * sc;
    }
    double e = 0;
    for (double v : r) e += v * v;
    return cx * e;
}

// ---- Packed path ----

namespace {

constexpr int kBlockElems = kGroupRows * kBlockPixels;  // int16 per (group, block)
// Rows of one packed table part kept on the stack during an evaluation.
constexpr int kMaxPartRows = 256;
// Pixels per view: keeps n * (q . j) and S * sum(q) far inside int64.
constexpr int kMaxPixels = 1 << 16;

#if defined(__SSE2__) && !defined(__aarch64__)
// pmaddwd lanes hold two products, each |j q| <= 4080 * 32767, so 8 accumulations stay below 2^31.
constexpr int kSseFlushBlocks = 8;

inline __m128i widen_add(__m128i acc64, __m128i v32) {
    const __m128i sign = _mm_srai_epi32(v32, 31);
    return _mm_add_epi64(acc64, _mm_add_epi64(_mm_unpacklo_epi32(v32, sign), _mm_unpackhi_epi32(v32, sign)));
}

inline std::int64_t hsum64(__m128i v) {
    alignas(16) std::int64_t l[2];
    _mm_store_si128(reinterpret_cast<__m128i*>(l), v);
    return l[0] + l[1];
}

// AVX2 (chosen at run time where the CPU has it): the same packed layout, two rows of a block per 256-bit
// load against the block's samples in both halves; same lanes, same flush bound, same exact sums.
__attribute__((target("avx2"))) void dots_avx2(const std::int16_t* table, int groups, int blocks,
                                               const std::int16_t* samples, std::int64_t* dots) {
    for (int g = 0; g < groups; ++g) {
        const __m256i* t =
            reinterpret_cast<const __m256i*>(table + static_cast<std::size_t>(g) * blocks * kBlockElems);
        __m256i a0 = _mm256_setzero_si256(), a1 = a0, a2 = a0, a3 = a0;  // int64 lanes, one row each
        for (int b0 = 0; b0 < blocks; b0 += kSseFlushBlocks) {
            const int b1 = std::min(blocks, b0 + kSseFlushBlocks);
            __m256i s01 = _mm256_setzero_si256(), s23 = s01;  // int32: row 0 | row 1, row 2 | row 3
            for (int b = b0; b < b1; ++b) {
                const __m256i x = _mm256_broadcastsi128_si256(
                    _mm_loadu_si128(reinterpret_cast<const __m128i*>(samples) + b));
                s01 = _mm256_add_epi32(s01, _mm256_madd_epi16(_mm256_load_si256(t + 2 * b), x));
                s23 = _mm256_add_epi32(s23, _mm256_madd_epi16(_mm256_load_si256(t + 2 * b + 1), x));
            }
            a0 = _mm256_add_epi64(a0, _mm256_cvtepi32_epi64(_mm256_castsi256_si128(s01)));
            a1 = _mm256_add_epi64(a1, _mm256_cvtepi32_epi64(_mm256_extracti128_si256(s01, 1)));
            a2 = _mm256_add_epi64(a2, _mm256_cvtepi32_epi64(_mm256_castsi256_si128(s23)));
            a3 = _mm256_add_epi64(a3, _mm256_cvtepi32_epi64(_mm256_extracti128_si256(s23, 1)));
        }
        alignas(32) std::int64_t l[4][4];
        _mm256_store_si256(reinterpret_cast<__m256i*>(l[0]), a0);
        _mm256_store_si256(reinterpret_cast<__m256i*>(l[1]), a1);
        _mm256_store_si256(reinterpret_cast<__m256i*>(l[2]), a2);
        _mm256_store_si256(reinterpret_cast<__m256i*>(l[3]), a3);
        for (int r = 0; r < kGroupRows; ++r) dots[4 * g + r] = l[r][0] + l[r][1] + l[r][2] + l[r][3];
    }
}

#define FACECAP_HAVE_DOT_AVX2 1

void dots_simd(const std::int16_t* table, int groups, int blocks, const std::int16_t* samples,
               std::int64_t* dots) {
    for (int g = 0; g < groups; ++g) {
        const __m128i* t =
            reinterpret_cast<const __m128i*>(table + static_cast<std::size_t>(g) * blocks * kBlockElems);
        __m128i a0 = _mm_setzero_si128(), a1 = a0, a2 = a0, a3 = a0;
        for (int b0 = 0; b0 < blocks; b0 += kSseFlushBlocks) {
            const int b1 = std::min(blocks, b0 + kSseFlushBlocks);
            __m128i s0 = _mm_setzero_si128(), s1 = s0, s2 = s0, s3 = s0;
            for (int b = b0; b < b1; ++b) {
                const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(samples) + b);
                const __m128i* tb = t + 4 * b;
                s0 = _mm_add_epi32(s0, _mm_madd_epi16(_mm_load_si128(tb), x));
                s1 = _mm_add_epi32(s1, _mm_madd_epi16(_mm_load_si128(tb + 1), x));
                s2 = _mm_add_epi32(s2, _mm_madd_epi16(_mm_load_si128(tb + 2), x));
                s3 = _mm_add_epi32(s3, _mm_madd_epi16(_mm_load_si128(tb + 3), x));
            }
            a0 = widen_add(a0, s0);
            a1 = widen_add(a1, s1);
            a2 = widen_add(a2, s2);
            a3 = widen_add(a3, s3);
        }
        dots[4 * g] = hsum64(a0);
        dots[4 * g + 1] = hsum64(a1);
        dots[4 * g + 2] = hsum64(a2);
        dots[4 * g + 3] = hsum64(a3);
    }
}

void sums_simd(const std::int16_t* samples, int blocks, std::int64_t& sum, std::int64_t& sum_sq) {
    // Squares: two per lane, <= 2 * 4080^2, so 64 blocks stay below 2^31.
    const __m128i ones = _mm_set1_epi16(1);
    __m128i s64 = _mm_setzero_si128(), q64 = s64;
    for (int b0 = 0; b0 < blocks; b0 += 64) {
        const int b1 = std::min(blocks, b0 + 64);
        __m128i s = _mm_setzero_si128(), q = s;
        for (int b = b0; b < b1; ++b) {
            const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(samples) + b);
            s = _mm_add_epi32(s, _mm_madd_epi16(x, ones));
            q = _mm_add_epi32(q, _mm_madd_epi16(x, x));
        }
        s64 = widen_add(s64, s);
        q64 = widen_add(q64, q);
    }
    sum = hsum64(s64);
    sum_sq = hsum64(q64);
}
#define FACECAP_HAVE_DOT_SIMD 1
#elif defined(__aarch64__)
// vmlal lanes hold one product each, |j q| <= 4080 * 32767, so 16 accumulations stay below 2^31.
constexpr int kNeonFlushBlocks = 16;

void dots_simd(const std::int16_t* table, int groups, int blocks, const std::int16_t* samples,
               std::int64_t* dots) {
    for (int g = 0; g < groups; ++g) {
        const std::int16_t* t = table + static_cast<std::size_t>(g) * blocks * kBlockElems;
        int64x2_t a0 = vdupq_n_s64(0), a1 = a0, a2 = a0, a3 = a0;
        for (int b0 = 0; b0 < blocks; b0 += kNeonFlushBlocks) {
            const int b1 = std::min(blocks, b0 + kNeonFlushBlocks);
            int32x4_t l0 = vdupq_n_s32(0), l1 = l0, l2 = l0, l3 = l0, h0 = l0, h1 = l0, h2 = l0, h3 = l0;
            for (int b = b0; b < b1; ++b) {
                const int16x8_t x = vld1q_s16(samples + b * kBlockPixels);
                const int16x4_t xl = vget_low_s16(x);
                const std::int16_t* tb = t + b * kBlockElems;
                const int16x8_t t0 = vld1q_s16(tb), t1 = vld1q_s16(tb + 8), t2 = vld1q_s16(tb + 16),
                                t3 = vld1q_s16(tb + 24);
                l0 = vmlal_s16(l0, vget_low_s16(t0), xl);
                h0 = vmlal_high_s16(h0, t0, x);
                l1 = vmlal_s16(l1, vget_low_s16(t1), xl);
                h1 = vmlal_high_s16(h1, t1, x);
                l2 = vmlal_s16(l2, vget_low_s16(t2), xl);
                h2 = vmlal_high_s16(h2, t2, x);
                l3 = vmlal_s16(l3, vget_low_s16(t3), xl);
                h3 = vmlal_high_s16(h3, t3, x);
            }
            a0 = vpadalq_s32(vpadalq_s32(a0, l0), h0);
            a1 = vpadalq_s32(vpadalq_s32(a1, l1), h1);
            a2 = vpadalq_s32(vpadalq_s32(a2, l2), h2);
            a3 = vpadalq_s32(vpadalq_s32(a3, l3), h3);
        }
        dots[4 * g] = vaddvq_s64(a0);
        dots[4 * g + 1] = vaddvq_s64(a1);
        dots[4 * g + 2] = vaddvq_s64(a2);
        dots[4 * g + 3] = vaddvq_s64(a3);
    }
}

void sums_simd(const std::int16_t* samples, int blocks, std::int64_t& sum, std::int64_t& sum_sq) {
    // Squares: one per lane and block, <= 4080^2, so 64 blocks stay below 2^31.
    int64x2_t s64 = vdupq_n_s64(0), q64 = s64;
    for (int b0 = 0; b0 < blocks; b0 += 64) {
        const int b1 = std::min(blocks, b0 + 64);
        int32x4_t s = vdupq_n_s32(0), ql = s, qh = s;
        for (int b = b0; b < b1; ++b) {
            const int16x8_t x = vld1q_s16(samples + b * kBlockPixels);
            s = vpadalq_s16(s, x);
            ql = vmlal_s16(ql, vget_low_s16(x), vget_low_s16(x));
            qh = vmlal_high_s16(qh, x, x);
        }
        s64 = vpadalq_s32(s64, s);
        q64 = vpadalq_s32(vpadalq_s32(q64, ql), qh);
    }
    sum = vaddvq_s64(s64);
    sum_sq = vaddvq_s64(q64);
}
#define FACECAP_HAVE_DOT_SIMD 1
#endif

// Portable: exact for any int16 input (products into int64).
void dots_scalar(const std::int16_t* table, int groups, int blocks, const std::int16_t* samples,
                 std::int64_t* dots) {
    for (int g = 0; g < groups; ++g) {
        const std::int16_t* t = table + static_cast<std::size_t>(g) * blocks * kBlockElems;
        std::int64_t acc[kGroupRows] = {};
        for (int b = 0; b < blocks; ++b) {
            const std::int16_t* x = samples + b * kBlockPixels;
            for (int r = 0; r < kGroupRows; ++r) {
                const std::int16_t* tr = t + b * kBlockElems + r * kBlockPixels;
                for (int l = 0; l < kBlockPixels; ++l) acc[r] += static_cast<std::int32_t>(tr[l]) * x[l];
            }
        }
        for (int r = 0; r < kGroupRows; ++r) dots[kGroupRows * g + r] = acc[r];
    }
}

void sums_scalar(const std::int16_t* samples, int blocks, std::int64_t& sum, std::int64_t& sum_sq) {
    std::int64_t s = 0, q = 0;
    for (int i = 0; i < blocks * kBlockPixels; ++i) {
        s += samples[i];
        q += static_cast<std::int32_t>(samples[i]) * samples[i];
    }
    sum = s;
    sum_sq = q;
}

int round_up(int v, int m) {
    return (v + m - 1) / m * m;
}

}  // namespace

AlignedI16::AlignedI16(std::size_t n) : n_(n) {
    const std::size_t bytes = std::max<std::size_t>(64, (n * sizeof(std::int16_t) + 63) / 64 * 64);
    void* p = std::aligned_alloc(64, bytes);
    if (!p) throw std::bad_alloc();
    std::fill_n(static_cast<std::uint8_t*>(p), bytes, std::uint8_t{0});
    p_.reset(static_cast<std::int16_t*>(p));
}

void AlignedI16::Free::operator()(std::int16_t* p) const {
    std::free(p);
}

std::size_t PackedView::bytes() const {
    return q.size() * sizeof(std::int16_t) +
           (scale.size() + xt_mean.size() + u_mean.size()) * sizeof(double) +
           sums.size() * sizeof(std::int64_t);
}

PackedView pack_view(const QuantizedView& qv, std::span<const int> order) {
    if (qv.pixels <= 0 || qv.pixels > kMaxPixels)
        throw std::invalid_argument("pack_view: pixel count " + std::to_string(qv.pixels) + " outside 1.." +
                                    std::to_string(kMaxPixels));
    PackedView v;
    v.pixels = qv.pixels;
    v.blocks = (qv.pixels + kBlockPixels - 1) / kBlockPixels;
    v.modes = qv.modes;
    v.params = qv.params;
    v.error_rows = round_up(1 + qv.modes, kGroupRows);
    v.update_rows = round_up(qv.params, kGroupRows);
    if (!order.empty() && order.size() != static_cast<std::size_t>(qv.pixels))
        throw std::invalid_argument("pack_view: pixel order of " + std::to_string(order.size()) + " for " +
                                    std::to_string(qv.pixels) + " pixels");
    if (v.error_rows > kMaxPartRows || v.update_rows > kMaxPartRows)
        throw std::invalid_argument("pack_view: more than " + std::to_string(kMaxPartRows) + " table rows");
    const int rows = v.error_rows + v.update_rows;
    v.q = AlignedI16(static_cast<std::size_t>(rows) * static_cast<std::size_t>(v.blocks) * kBlockPixels);
    v.scale.assign(static_cast<std::size_t>(rows), 0.0);
    v.sums.assign(static_cast<std::size_t>(rows), 0);
    auto put = [&](int packed_row, const QuantizedRows& t, int row) {
        const int g = packed_row / kGroupRows, r = packed_row % kGroupRows;
        const std::int16_t* src = t.row(row);
        for (int i = 0; i < v.pixels; ++i) {
            const std::size_t at =
                ((static_cast<std::size_t>(g) * v.blocks + static_cast<std::size_t>(i / kBlockPixels)) *
                     kGroupRows +
                 static_cast<std::size_t>(r)) *
                    kBlockPixels +
                static_cast<std::size_t>(i % kBlockPixels);
            v.q.data()[at] = src[order.empty() ? i : order[static_cast<std::size_t>(i)]];
        }
        v.scale[static_cast<std::size_t>(packed_row)] = t.scale[static_cast<std::size_t>(row)];
        v.sums[static_cast<std::size_t>(packed_row)] = t.sums[static_cast<std::size_t>(row)];
    };
    put(0, qv.mean, 0);
    for (int k = 0; k < qv.modes; ++k) put(1 + k, qv.modes_q, k);
    for (int k = 0; k < qv.params; ++k) put(v.error_rows + k, qv.update, k);
    v.xt_mean = qv.xt_mean;
    v.u_mean = qv.u_mean;
    v.mean_sq = qv.mean_sq;
    return v;
}

void packed_dots(const PackedView& v, int first_row, int rows, const std::int16_t* samples,
                 std::int64_t* dots, Isa isa) {
    const std::int16_t* table = v.q.data() + static_cast<std::size_t>(first_row) * v.blocks * kBlockPixels;
    const int groups = rows / kGroupRows;
#if defined(FACECAP_HAVE_DOT_AVX2)
    if (isa == Isa::Avx2 && isa_available(Isa::Avx2)) return dots_avx2(table, groups, v.blocks, samples, dots);
    if (isa == Isa::Sse2 || isa == Isa::Avx2) return dots_simd(table, groups, v.blocks, samples, dots);
#elif defined(FACECAP_HAVE_DOT_SIMD)
    if (isa == Isa::Neon) return dots_simd(table, groups, v.blocks, samples, dots);
#else
    (void)isa;
#endif
    dots_scalar(table, groups, v.blocks, samples, dots);
}

void sample_sums(const std::int16_t* samples, int blocks, std::int64_t& sum, std::int64_t& sum_sq,
                 Isa isa) {
#if defined(FACECAP_HAVE_DOT_SIMD)
    if (isa != Isa::Scalar) return sums_simd(samples, blocks, sum, sum_sq);
#else
    (void)isa;
#endif
    sums_scalar(samples, blocks, sum, sum_sq);
}

namespace {

// w . j' for packed row r from its exact integer dot product.
inline double projection(const PackedView& v, const FixedEvalState& st, int r, std::int64_t dot) {
    const std::int64_t num =
        static_cast<std::int64_t>(v.pixels) * dot - st.sum * v.sums[static_cast<std::size_t>(r)];
    return v.scale[static_cast<std::size_t>(r)] * static_cast<double>(num) * st.g;
}

}  // namespace

double packed_error(const PackedView& v, double cx, const std::int16_t* samples, FixedEvalState& st,
                    Isa isa) {
    std::int64_t sum = 0, sum_sq = 0;
    sample_sums(samples, v.blocks, sum, sum_sq, isa);
    const std::int64_t n = v.pixels;
    const std::int64_t n_norm2 = n * sum_sq - sum * sum;  // n ||j - mean||^2, exact
    st.sum = sum;
    st.flat = !(n_norm2 > 0);
    if (st.flat) {
        st.g = 0;
        return std::numeric_limits<double>::infinity();
    }
    st.g = 1.0 / std::sqrt(static_cast<double>(n) * static_cast<double>(n_norm2));
    std::int64_t dots[kMaxPartRows];
    packed_dots(v, 0, v.error_rows, samples, dots, isa);
    double err = 1.0 - 2.0 * projection(v, st, 0, dots[0]) + v.mean_sq;  // ||j' - x-bar||^2
    for (int k = 0; k < v.modes; ++k) {
        const double xi = projection(v, st, 1 + k, dots[1 + k]) - v.xt_mean[static_cast<std::size_t>(k)];
        err -= xi * xi;
    }
    return cx * (err > 0 ? err : 0.0);
}

void packed_update(const PackedView& v, const std::int16_t* samples, const FixedEvalState& st, double* dp,
                   Isa isa) {
    if (st.flat) {
        std::fill_n(dp, v.params, 0.0);
        return;
    }
    std::int64_t dots[kMaxPartRows];
    packed_dots(v, v.error_rows, v.update_rows, samples, dots, isa);
    for (int k = 0; k < v.params; ++k)
        dp[k] = projection(v, st, v.error_rows + k, dots[k]) - v.u_mean[static_cast<std::size_t>(k)];
}

}  // namespace facecap::tracker::internal
