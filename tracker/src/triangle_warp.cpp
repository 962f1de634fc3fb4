// The tracker's triangle warp: samples in triangle order (TrianglePlan), each one's span start computed from
// its exact int64 products in vector lanes and its steps by one multiply (AVX2 eight at a time, NEON four,
// and a scalar reference), and the ViewWarp that picks the warp of an ISA. docs/warp.md.
#include <algorithm>
#include <cstdint>
#include <numeric>

#include "facecap/tracker/internal/span_warp.hpp"
#include "facecap/tracker/internal/warp_fixed_impl.hpp"
#include "warp_sample_neon.hpp"
#include "warp_sample_x86.hpp"

namespace facecap::tracker::internal {

TrianglePlan TrianglePlan::build(const BaryLut& lut) {
    TrianglePlan p;
    const auto spans = lut.spans();
    std::vector<int> by_triangle(spans.size());
    std::iota(by_triangle.begin(), by_triangle.end(), 0);
    // By triangle, then mask order (std::sort: no temporary buffer).
    std::sort(by_triangle.begin(), by_triangle.end(), [&](int a, int b) {
        return spans[a].triangle != spans[b].triangle ? spans[a].triangle < spans[b].triangle : a < b;
    });
    const std::size_t n = static_cast<std::size_t>(lut.pixel_count());
    p.order.reserve(n);
    p.w0.reserve(n + kPad), p.w1.reserve(n + kPad), p.index.reserve(n + kPad);
    for (int s : by_triangle) {
        const LutSpan& span = spans[static_cast<std::size_t>(s)];
        if (p.runs.empty() || p.runs.back().triangle != span.triangle)
            p.runs.push_back({span.triangle, static_cast<int>(p.order.size()), 0});
        for (int i = 0; i < span.length; ++i) {
            p.order.push_back(span.first_pixel + i);
            p.w0.push_back(span.w0_q30);
            p.w1.push_back(span.w1_q30);
            p.index.push_back(i);
        }
        p.runs.back().count += span.length;
    }
    p.w0.resize(p.order.size() + kPad, 0);
    p.w1.resize(p.order.size() + kPad, 0);
    p.index.resize(p.order.size() + kPad, 0);
    p.span_plan = SpanWarpPlan::build(lut);
    return p;
}

namespace {

// x2 * 2^30 + 2^29: adding it before the shift gives s2 + round(. / 2^30) in bits 30..61 (mod 2^32).
inline std::int64_t start_bias(std::int32_t s2) {
    return static_cast<std::int64_t>(static_cast<std::uint64_t>(static_cast<std::int64_t>(s2)) << 30) +
           (std::int64_t{1} << 29);
}

// The scalar reference: each sample's coordinate from its span's start and index, clamped and sampled.
int warp_triangles_scalar(const FrameGeometry& g, const TriangleSetup* setups, const TrianglePlan& p,
                          std::int16_t* out) {
    int outside = 0;
    for (const TrianglePlan::Run& run : p.runs) {
        const TriangleSetup& s = setups[run.triangle];
        for (int k = run.first; k < run.first + run.count; ++k) {
            std::int32_t x, y;
            span_start(s, LutSpan{0, 0, 0, 0, 0, p.w0[static_cast<std::size_t>(k)], p.w1[static_cast<std::size_t>(k)]},
                       x, y);
            const std::uint32_t i = static_cast<std::uint32_t>(p.index[static_cast<std::size_t>(k)]);
            x = static_cast<std::int32_t>(static_cast<std::uint32_t>(x) + i * static_cast<std::uint32_t>(s.step_x));
            y = static_cast<std::int32_t>(static_cast<std::uint32_t>(y) + i * static_cast<std::uint32_t>(s.step_y));
            outside += inside_frame(g, x, y) ? 0 : 1;
            out[k] = sample_bilinear(g, x, y);
        }
    }
    return outside;
}

#if defined(__x86_64__)
// Bits 30..61 of w0 d0 + w1 d1 + bias per int32 lane (the even lanes' products by _mm256_mul_epi32, the odd
// lanes' from the lanes shifted down), then + index * step.
__attribute__((target("avx2"))) inline __m256i avx2_coordinate(__m256i w0, __m256i w0o, __m256i w1, __m256i w1o,
                                                               __m256i d0, __m256i d1, __m256i bias,
                                                               __m256i index, __m256i step) {
    const __m256i even = _mm256_add_epi64(_mm256_add_epi64(_mm256_mul_epi32(w0, d0), _mm256_mul_epi32(w1, d1)), bias);
    const __m256i odd = _mm256_add_epi64(_mm256_add_epi64(_mm256_mul_epi32(w0o, d0), _mm256_mul_epi32(w1o, d1)), bias);
    const __m256i start = _mm256_blend_epi32(_mm256_srli_epi64(even, 30), _mm256_slli_epi64(odd, 2), 0xaa);
    return _mm256_add_epi32(start, _mm256_mullo_epi32(index, step));
}

// kCount: count the samples outside the frame (else the caller proved there are none).
template <bool kCount>
__attribute__((target("avx2"))) int warp_triangles_avx2(const FrameGeometry& g, const TriangleSetup* setups,
                                                        const TrianglePlan& p, std::int16_t* out) {
    const Avx2Sampler sampler = avx2_sampler(g);
    const __m256i zero = _mm256_setzero_si256();
    const __m256i xclamp = _mm256_set1_epi32(g.xclamp_q), yclamp = _mm256_set1_epi32(g.yclamp_q);
    const __m256i xmax = _mm256_set1_epi32(g.xmax_q), ymax = _mm256_set1_epi32(g.ymax_q);
    const int total = p.samples();
    int outside = 0;
    for (const TrianglePlan::Run& run : p.runs) {
        const TriangleSetup& s = setups[run.triangle];
        const __m256i dx0 = _mm256_set1_epi32(s.dx0), dx1 = _mm256_set1_epi32(s.dx1);
        const __m256i dy0 = _mm256_set1_epi32(s.dy0), dy1 = _mm256_set1_epi32(s.dy1);
        const __m256i bx = _mm256_set1_epi64x(start_bias(s.x2)), by = _mm256_set1_epi64x(start_bias(s.y2));
        const __m256i sx = _mm256_set1_epi32(s.step_x), sy = _mm256_set1_epi32(s.step_y);
        const int end = run.first + run.count;
        for (int k = run.first; k < end; k += 8) {
            // Lanes past the run hold other samples' weights: clamped, sampled, never stored or counted.
            const __m256i w0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p.w0.data() + k));
            const __m256i w1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p.w1.data() + k));
            const __m256i index = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p.index.data() + k));
            const __m256i w0o = _mm256_srli_epi64(w0, 32), w1o = _mm256_srli_epi64(w1, 32);
            const __m256i x = avx2_coordinate(w0, w0o, w1, w1o, dx0, dx1, bx, index, sx);
            const __m256i y = avx2_coordinate(w0, w0o, w1, w1o, dy0, dy1, by, index, sy);
            if constexpr (kCount) {
                const int n = std::min(8, end - k);
                const __m256i out_lanes =
                    _mm256_or_si256(_mm256_or_si256(_mm256_cmpgt_epi32(zero, x), _mm256_cmpgt_epi32(x, xmax)),
                                    _mm256_or_si256(_mm256_cmpgt_epi32(zero, y), _mm256_cmpgt_epi32(y, ymax)));
                const unsigned bits = static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(out_lanes)));
                outside += __builtin_popcount(bits & ((1u << n) - 1u));
            }
            const __m256i cx = _mm256_max_epi32(_mm256_min_epi32(x, xclamp), zero);
            const __m256i cy = _mm256_max_epi32(_mm256_min_epi32(y, yclamp), zero);
            // Whole vectors: lanes past the run are overwritten by the next runs; none past the last sample.
            avx2_store_samples(avx2_sample8(sampler, cx, cy), total - k, out + k);
        }
    }
    return outside;
}
#endif

#if defined(__aarch64__)
// Bits 30..61 of w0 d0 + w1 d1 + bias per lane (vmlal on each half, vshrn narrows), then + index * step.
// d = {d0, d1} of one axis.
inline int32x4_t neon_coordinate(int32x4_t w0, int32x4_t w1, int32x2_t d, int64x2_t bias, int32x4_t index,
                                 int32x4_t step) {
    const int64x2_t lo = vmlal_lane_s32(vmlal_lane_s32(bias, vget_low_s32(w0), d, 0), vget_low_s32(w1), d, 1);
    const int64x2_t hi = vmlal_high_lane_s32(vmlal_high_lane_s32(bias, w0, d, 0), w1, d, 1);
    return vmlaq_s32(vshrn_high_n_s64(vshrn_n_s64(lo, 30), hi, 30), index, step);
}

template <bool kCount>
int warp_triangles_neon(const FrameGeometry& g, const TriangleSetup* setups, const TrianglePlan& p,
                        std::int16_t* out) {
    const NeonFrame f = neon_frame(g);
    const int total = p.samples();
    uint32x4_t outside = vdupq_n_u32(0);
    const std::int32_t lane_ids[4] = {0, 1, 2, 3};
    const int32x4_t lanes = vld1q_s32(lane_ids);
    for (const TrianglePlan::Run& run : p.runs) {
        const TriangleSetup& s = setups[run.triangle];
        const std::int32_t dxs[2] = {s.dx0, s.dx1}, dys[2] = {s.dy0, s.dy1};
        const int32x2_t dx = vld1_s32(dxs), dy = vld1_s32(dys);
        const int64x2_t bx = vdupq_n_s64(start_bias(s.x2)), by = vdupq_n_s64(start_bias(s.y2));
        const int32x4_t sx = vdupq_n_s32(s.step_x), sy = vdupq_n_s32(s.step_y);
        const int end = run.first + run.count;
        for (int k = run.first; k < end; k += 4) {
            // Lanes past the run hold other samples' weights: clamped, sampled, never stored or counted.
            const int32x4_t w0 = vld1q_s32(p.w0.data() + k), w1 = vld1q_s32(p.w1.data() + k);
            const int32x4_t index = vld1q_s32(p.index.data() + k);
            const int32x4_t x = neon_coordinate(w0, w1, dx, bx, index, sx);
            const int32x4_t y = neon_coordinate(w0, w1, dy, by, index, sy);
            const uint16x4_t r = neon_sample4(f, x, y);
            if constexpr (kCount) {
                const uint32x4_t live = vcltq_s32(lanes, vdupq_n_s32(end - k));
                outside = vsubq_u32(outside, vbicq_u32(live, neon_inside(f, x, y)));  // -1 where outside
            }
            // Whole vectors: lanes past the run are overwritten by the next runs; none past the last sample.
            if (k + 4 <= total) {
                vst1_s16(out + k, vreinterpret_s16_u16(r));
            } else {
                std::int16_t tail[4];
                vst1_s16(tail, vreinterpret_s16_u16(r));
                for (int i = 0; i < total - k; ++i) out[k + i] = tail[i];
            }
        }
    }
    return static_cast<int>(vaddvq_u32(outside));
}
#endif

}  // namespace

WarpResult warp_fixed_triangles(const cv::Mat& frame, std::span<const std::int32_t> v, const BaryLut& lut,
                                const TrianglePlan& plan, std::int16_t* out, Isa isa) {
    TriangleSetups setups;
    const WarpStatus status = setups.prepare(frame, v, lut);
    if (status != WarpStatus::Ok) return {status, 0};
    const FrameGeometry g = frame_geometry(frame);
#if defined(__x86_64__)
    if (isa == Isa::Avx2 && isa_available(Isa::Avx2))
        return {WarpStatus::Ok, plan.span_plan.covers(frame, v)
                                    ? warp_triangles_avx2<false>(g, setups.data(), plan, out)
                                    : warp_triangles_avx2<true>(g, setups.data(), plan, out)};
#elif defined(__aarch64__)
    if (isa == Isa::Neon)
        return {WarpStatus::Ok, plan.span_plan.covers(frame, v)
                                    ? warp_triangles_neon<false>(g, setups.data(), plan, out)
                                    : warp_triangles_neon<true>(g, setups.data(), plan, out)};
#endif
    (void)isa;
    return {WarpStatus::Ok, warp_triangles_scalar(g, setups.data(), plan, out)};
}

ViewWarp::ViewWarp(const BaryLut& lut, Isa isa)
    : isa_(isa), triangles_(isa == Isa::Avx2 || isa == Isa::Neon) {
    if (triangles_)
        plan_ = TrianglePlan::build(lut);
    else
        plan_.span_plan = SpanWarpPlan::build(lut);
}

WarpResult ViewWarp::warp(const cv::Mat& frame, std::span<const std::int32_t> v, const BaryLut& lut,
                          std::int16_t* out) const {
    return triangles_ ? warp_fixed_triangles(frame, v, lut, plan_, out, isa_)
                      : warp_fixed_spans(frame, v, lut, out, isa_, &plan_.span_plan);
}

}  // namespace facecap::tracker::internal
