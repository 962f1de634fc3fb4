// The tracker's span warp (mask order): span by span, the clamp and frame test hoisted to whole spans or, by
// SpanWarpPlan, to the whole warp; scalar, SSE2 and AVX2 samplers. docs/warp.md.
#include <algorithm>
#include <cstdint>
#include <cstring>

#include "facecap/tracker/internal/span_warp.hpp"
#include "facecap/tracker/internal/warp_fixed_impl.hpp"
#include "warp_sample_x86.hpp"

#if defined(__SSE2__) && !defined(__aarch64__)
#include <immintrin.h>
#endif

namespace facecap::tracker::internal {


namespace {

constexpr int kDrop = kVertexFracBits - kBilinearBits;
constexpr std::int32_t kOne = std::int32_t{1} << kBilinearBits;
constexpr int kShift = 2 * kBilinearBits - kSampleFracBits;

// Coordinates are linear along a span: both ends inside the clamp box means every pixel is, so the per-pixel
// clamp and frame test are identities there.
inline bool span_inside(const FrameGeometry& g, const TriangleSetup& s, std::int32_t x, std::int32_t y, int n) {
    const std::int64_t xe = x + static_cast<std::int64_t>(n - 1) * s.step_x;
    const std::int64_t ye = y + static_cast<std::int64_t>(n - 1) * s.step_y;
    return std::min<std::int64_t>(x, xe) >= 0 && std::max<std::int64_t>(x, xe) <= g.xclamp_q &&
           std::min<std::int64_t>(y, ye) >= 0 && std::max<std::int64_t>(y, ye) <= g.yclamp_q;
}

// sample_bilinear without the clamps, for coordinates inside the clamp box.
inline std::int16_t sample_inside(const std::uint8_t* base, std::ptrdiff_t stride, std::int32_t x, std::int32_t y) {
    const std::int32_t fx = (x >> kDrop) & (kOne - 1), fy = (y >> kDrop) & (kOne - 1);
    const std::uint8_t* p = base + static_cast<std::ptrdiff_t>(y >> 16) * stride + (x >> 16);
    const std::int32_t top = p[0] * (kOne - fx) + p[1] * fx;
    const std::int32_t bottom = p[stride] * (kOne - fx) + p[stride + 1] * fx;
    const std::int32_t val = top * (kOne - fy) + bottom * fy;
    return static_cast<std::int16_t>((val + (1 << (kShift - 1))) >> kShift);
}

int warp_spans_scalar(const FrameGeometry& g, const TriangleSetup* setups, const BaryLut& lut, std::int16_t* out) {
    int outside = 0;
    for (const LutSpan& span : lut.spans()) {
        const TriangleSetup& s = setups[span.triangle];
        std::int32_t x, y;
        span_start(s, span, x, y);
        std::int16_t* o = out + span.first_pixel;
        const int n = span.length;
        if (span_inside(g, s, x, y, n)) {
            const std::int32_t sx = s.step_x, sy = s.step_y;
            for (int i = 0; i < n; ++i) {
                o[i] = sample_inside(g.base, g.stride, x, y);
                x += sx;
                y += sy;
            }
        } else {
            for (int i = 0; i < n; ++i) {
                outside += inside_frame(g, x, y) ? 0 : 1;
                o[i] = sample_bilinear(g, x, y);
                x += s.step_x;
                y += s.step_y;
            }
        }
    }
    return outside;
}

#if defined(__SSE2__) && !defined(__aarch64__)
#define FACECAP_HAVE_SPAN_SSE2 1
constexpr int kSpanBlock = 256;  // coordinates gathered per SSE2 pass
// The SSE2 pass computes y * stride with pmaddwd on the low 16 bits of each lane.
constexpr std::ptrdiff_t kSse2MaxStride = 32767;

inline int load_pair(const std::uint8_t* p) {  // a pixel and its right neighbour, left in the low byte
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return v;
}

// Samples n coordinates inside the clamp box, 4 at a time, with the integer arithmetic of sample_bilinear:
// pmaddwd forms p0 (1 - fx) + p1 fx per row, and the vertical blend of the two rows (up to 19 bits) is split
// into its high and low parts, t = 256 t1 + t0, each blended exactly by pmaddwd. xs and ys hold at least n
// rounded up to 4 entries, those past n repeating entry n - 1.
void sample_inside_sse2(const FrameGeometry& g, const std::int32_t* xs, const std::int32_t* ys, int n,
                        std::int16_t* out) {
    const __m128i frac = _mm_set1_epi32(kOne - 1), one = _mm_set1_epi32(kOne), zero = _mm_setzero_si128();
    const __m128i stride = _mm_set1_epi32(static_cast<std::int32_t>(g.stride));
    const __m128i low8 = _mm_set1_epi32(0xff), round = _mm_set1_epi32(1 << (kShift - 1));
    const std::uint8_t* base = g.base;
    const std::ptrdiff_t st = g.stride;
    alignas(16) std::int32_t off[4];
    for (int i = 0; i < n; i += 4) {
        const __m128i x = _mm_load_si128(reinterpret_cast<const __m128i*>(xs + i));
        const __m128i y = _mm_load_si128(reinterpret_cast<const __m128i*>(ys + i));
        const __m128i fx = _mm_and_si128(_mm_srai_epi32(x, kDrop), frac);
        const __m128i fy = _mm_and_si128(_mm_srai_epi32(y, kDrop), frac);
        // int16 pairs (1 - f, f) per lane.
        const __m128i wx = _mm_or_si128(_mm_sub_epi32(one, fx), _mm_slli_epi32(fx, 16));
        const __m128i wy = _mm_or_si128(_mm_sub_epi32(one, fy), _mm_slli_epi32(fy, 16));
        // Row y >> 16 < 2^13 and the stride < 2^15 sit in the low halves of the lanes (high halves zero).
        const __m128i o = _mm_add_epi32(_mm_madd_epi16(_mm_srai_epi32(y, 16), stride), _mm_srai_epi32(x, 16));
        _mm_store_si128(reinterpret_cast<__m128i*>(off), o);
        __m128i px = _mm_cvtsi32_si128(load_pair(base + off[0]));
        px = _mm_insert_epi16(px, load_pair(base + off[1]), 1);
        px = _mm_insert_epi16(px, load_pair(base + off[2]), 2);
        px = _mm_insert_epi16(px, load_pair(base + off[3]), 3);
        px = _mm_insert_epi16(px, load_pair(base + off[0] + st), 4);
        px = _mm_insert_epi16(px, load_pair(base + off[1] + st), 5);
        px = _mm_insert_epi16(px, load_pair(base + off[2] + st), 6);
        px = _mm_insert_epi16(px, load_pair(base + off[3] + st), 7);
        const __m128i top = _mm_madd_epi16(_mm_unpacklo_epi8(px, zero), wx);  // <= 255 * 2^11
        const __m128i bot = _mm_madd_epi16(_mm_unpackhi_epi8(px, zero), wx);
        const __m128i hi = _mm_or_si128(_mm_srli_epi32(top, 8), _mm_slli_epi32(_mm_srli_epi32(bot, 8), 16));
        const __m128i lo =
            _mm_or_si128(_mm_and_si128(top, low8), _mm_slli_epi32(_mm_and_si128(bot, low8), 16));
        const __m128i v = _mm_add_epi32(_mm_slli_epi32(_mm_madd_epi16(hi, wy), 8), _mm_madd_epi16(lo, wy));
        const __m128i r = _mm_srai_epi32(_mm_add_epi32(v, round), kShift);  // 0 .. 4080
        const __m128i r16 = _mm_packs_epi32(r, r);
        const int left = n - i;
        if (left >= 4) {
            _mm_storel_epi64(reinterpret_cast<__m128i*>(out + i), r16);
        } else {
            std::int16_t tail[8];
            _mm_storeu_si128(reinterpret_cast<__m128i*>(tail), r16);
            std::memcpy(out + i, tail, static_cast<std::size_t>(left) * sizeof(std::int16_t));
        }
    }
}

// The same samples eight at a time with AVX2 gathers (chosen at run time). xs and ys hold n rounded up to 8
// entries.
__attribute__((target("avx2"))) void sample_inside_avx2(const FrameGeometry& g, const std::int32_t* xs,
                                                        const std::int32_t* ys, int n, std::int16_t* out) {
    const Avx2Sampler s = avx2_sampler(g);
    for (int i = 0; i < n; i += 8) {
        const __m256i x = _mm256_load_si256(reinterpret_cast<const __m256i*>(xs + i));
        const __m256i y = _mm256_load_si256(reinterpret_cast<const __m256i*>(ys + i));
        avx2_store_samples(avx2_sample8(s, x, y), n - i, out + i);
    }
}

int sample_clamped(const FrameGeometry& g, const std::int32_t* xs, const std::int32_t* ys, int n,
                   std::int16_t* out) {
    int outside = 0;
    for (int i = 0; i < n; ++i) {
        outside += inside_frame(g, xs[i], ys[i]) ? 0 : 1;
        out[i] = sample_bilinear(g, xs[i], ys[i]);
    }
    return outside;
}

// Samples one block of listed coordinates; returns the pixels outside the frame.
int sample_block(const FrameGeometry& g, std::int32_t* xs, std::int32_t* ys, int n, bool clamp, bool wide,
                 std::int16_t* out) {
    if (clamp) return sample_clamped(g, xs, ys, n, out);
    const int lanes = wide ? 8 : 4;
    for (int k = n; k < (n + lanes - 1) / lanes * lanes; ++k) xs[k] = xs[n - 1], ys[k] = ys[n - 1];
    if (wide)
        sample_inside_avx2(g, xs, ys, n, out);
    else
        sample_inside_sse2(g, xs, ys, n, out);
    return 0;
}

// Pass 1 (scalar adds) lists the coordinates of up to kSpanBlock pixels, pass 2 samples them: SSE2 when every
// span of the block lies inside the clamp box, else the clamped scalar sample. The LUT's spans cover the
// pixels in order, so the output is written sequentially.
// kAllInside: the caller proved every span inside the clamp box (SpanWarpPlan), so no span is tested.
template <bool kAllInside>
int warp_spans_sse2(const FrameGeometry& g, const TriangleSetup* setups, const BaryLut& lut, bool avx2,
                    std::int16_t* out) {
    alignas(32) std::int32_t xs[kSpanBlock + 8], ys[kSpanBlock + 8];
    int outside = 0, n = 0;
    bool clamp = false;
    for (const LutSpan& span : lut.spans()) {
        const TriangleSetup& s = setups[span.triangle];
        std::int32_t x, y;
        span_start(s, span, x, y);
        const int len = span.length;
        const bool inside = kAllInside || span_inside(g, s, x, y, len);
        clamp = clamp || !inside;
        // Additions modulo 2^32, as warp_fixed's.
        std::uint32_t ux = static_cast<std::uint32_t>(x), uy = static_cast<std::uint32_t>(y);
        const std::uint32_t usx = static_cast<std::uint32_t>(s.step_x), usy = static_cast<std::uint32_t>(s.step_y);
        for (int i = 0; i < len; ++i) {
            xs[n] = static_cast<std::int32_t>(ux);
            ys[n] = static_cast<std::int32_t>(uy);
            ux += usx;
            uy += usy;
            if (++n == kSpanBlock) {
                outside += sample_block(g, xs, ys, n, clamp, avx2, out);
                out += n;
                n = 0;
                clamp = !inside;  // the rest of this span goes into the next block
            }
        }
    }
    if (n > 0) outside += sample_block(g, xs, ys, n, clamp, avx2, out);
    return outside;
}
#endif

}  // namespace

SpanWarpPlan SpanWarpPlan::build(const BaryLut& lut) {
    SpanWarpPlan p;
    const auto tris = lut.triangles();
    std::int64_t e = 0;
    int longest = 0;
    for (const LutSpan& span : lut.spans()) {
        const LutTriangle& t = tris[span.triangle];
        const std::int64_t last = span.length - 1;
        longest = std::max(longest, int{span.length});
        const std::int64_t w0[2] = {span.w0_q30, span.w0_q30 + last * t.gx_q30[0]};
        const std::int64_t w1[2] = {span.w1_q30, span.w1_q30 + last * t.gx_q30[1]};
        for (int k = 0; k < 2; ++k) {
            const std::int64_t w2 = std::int64_t{kLutWeightOne} - w0[k] - w1[k];
            e = std::max({e, -w0[k], -w1[k], -w2});
        }
        p.usable = true;
    }
    p.extrapolation_q30 = e;
    p.margin_q16 = longest / 2 + 1;
    if (e > (std::int64_t{2} << kLutWeightBits)) p.usable = false;
    return p;
}

// The clamped vertices' bounding box, widened by 2 e W and the rounding bound, inside the clamp box on both
// axes. e <= 2^31 and W <= 2^30 keep 2 e W below 2^63.
bool SpanWarpPlan::covers(const cv::Mat& frame, std::span<const std::int32_t> v) const {
    if (!usable || v.empty() || !warp_frame_ok(frame)) return false;
    const FrameGeometry g = frame_geometry(frame);
    std::int32_t x0 = kVertexClampQ, x1 = -kVertexClampQ, y0 = kVertexClampQ, y1 = -kVertexClampQ;
    for (std::size_t i = 0; i + 1 < v.size(); i += 2) {
        const std::int32_t x = clamp_vertex(v[i]), y = clamp_vertex(v[i + 1]);
        x0 = std::min(x0, x), x1 = std::max(x1, x);
        y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    const auto axis_inside = [&](std::int32_t lo, std::int32_t hi, std::int32_t clamp_q) {
        const std::int64_t w = std::int64_t{hi} - lo;
        const std::int64_t pad =
            ((2 * extrapolation_q30 * w + (std::int64_t{1} << kLutWeightBits) - 1) >> kLutWeightBits) +
            margin_q16;
        return lo - pad >= 0 && hi + pad <= clamp_q;
    };
    return axis_inside(x0, x1, g.xclamp_q) && axis_inside(y0, y1, g.yclamp_q);
}

WarpResult warp_fixed_spans(const cv::Mat& frame, std::span<const std::int32_t> v, const BaryLut& lut,
                            std::int16_t* out, Isa isa, const SpanWarpPlan* plan) {
    TriangleSetups setups;
    const WarpStatus status = setups.prepare(frame, v, lut);
    if (status != WarpStatus::Ok) return {status, 0};
    const FrameGeometry g = frame_geometry(frame);
#if defined(FACECAP_HAVE_SPAN_SSE2)
    const bool avx2 = isa == Isa::Avx2 && isa_available(Isa::Avx2);
    if ((isa == Isa::Sse2 || avx2) && (avx2 || g.stride <= kSse2MaxStride)) {
        const int outside = plan && plan->covers(frame, v)
                                ? warp_spans_sse2<true>(g, setups.data(), lut, avx2, out)
                                : warp_spans_sse2<false>(g, setups.data(), lut, avx2, out);
        return {WarpStatus::Ok, outside};
    }
#else
    (void)isa;
    (void)plan;
#endif
    return {WarpStatus::Ok, warp_spans_scalar(g, setups.data(), lut, out)};
}

}  // namespace facecap::tracker::internal
