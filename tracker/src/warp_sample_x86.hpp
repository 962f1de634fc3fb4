// The AVX2 bilinear sampler shared by the span warp and the triangle warp (x86-64, chosen at run time): the
// integer arithmetic of internal::sample_bilinear, eight coordinates inside the clamp box at a time.
#pragma once

#if defined(__x86_64__)
#include <immintrin.h>

#include "facecap/tracker/internal/warp_fixed_impl.hpp"

namespace facecap::tracker::internal {

struct Avx2Sampler {
    const int* top_base;     // the frame
    const int* bottom_base;  // the frame's second row, two bytes early
    __m256i stride;
};

__attribute__((target("avx2"))) inline Avx2Sampler avx2_sampler(const FrameGeometry& g) {
    return {reinterpret_cast<const int*>(g.base), reinterpret_cast<const int*>(g.base + g.stride - 2),
            _mm256_set1_epi32(static_cast<std::int32_t>(g.stride))};
}

// Eight samples (int32 lanes, 0..4080) at coordinates inside the clamp box. Each gather reads four bytes: the
// top pair at its offset (x0 <= cols - 2 on a row above the last, so the two bytes past it are in the frame),
// the bottom pair two bytes early (the row below the first, so never before the frame), taken from the high
// half.
__attribute__((target("avx2"))) inline __m256i avx2_sample8(const Avx2Sampler& s, __m256i x, __m256i y) {
    constexpr int kDrop = kVertexFracBits - kBilinearBits;
    constexpr int kOne = 1 << kBilinearBits;
    constexpr int kShift = 2 * kBilinearBits - kSampleFracBits;
    const __m256i frac = _mm256_set1_epi32(kOne - 1), one = _mm256_set1_epi32(kOne);
    const __m256i low8 = _mm256_set1_epi32(0xff), high8 = _mm256_set1_epi32(0xff00);
    const __m256i fx = _mm256_and_si256(_mm256_srai_epi32(x, kDrop), frac);
    const __m256i fy = _mm256_and_si256(_mm256_srai_epi32(y, kDrop), frac);
    const __m256i wx = _mm256_or_si256(_mm256_sub_epi32(one, fx), _mm256_slli_epi32(fx, 16));
    const __m256i off =
        _mm256_add_epi32(_mm256_mullo_epi32(_mm256_srai_epi32(y, 16), s.stride), _mm256_srai_epi32(x, 16));
    const __m256i t4 = _mm256_i32gather_epi32(s.top_base, off, 1);
    const __m256i b4 = _mm256_srli_epi32(_mm256_i32gather_epi32(s.bottom_base, off, 1), 16);
    // Byte pairs (p0, p1) to int16 pairs, blended by (1 - fx, fx).
    const __m256i t16 =
        _mm256_or_si256(_mm256_and_si256(t4, low8), _mm256_slli_epi32(_mm256_and_si256(t4, high8), 8));
    const __m256i b16 =
        _mm256_or_si256(_mm256_and_si256(b4, low8), _mm256_slli_epi32(_mm256_and_si256(b4, high8), 8));
    const __m256i top = _mm256_madd_epi16(t16, wx), bottom = _mm256_madd_epi16(b16, wx);
    const __m256i v = _mm256_add_epi32(_mm256_mullo_epi32(top, _mm256_sub_epi32(one, fy)),
                                       _mm256_mullo_epi32(bottom, fy));  // <= 255 * 2^22
    return _mm256_srai_epi32(_mm256_add_epi32(v, _mm256_set1_epi32(1 << (kShift - 1))), kShift);
}

// r0..r7 (int32, 0..4080) as int16 into out[0, n), n <= 8.
__attribute__((target("avx2"))) inline void avx2_store_samples(__m256i r, int n, std::int16_t* out) {
    const __m128i r16 = _mm256_castsi256_si128(_mm256_permute4x64_epi64(_mm256_packs_epi32(r, r), 0x08));
    if (n >= 8) {
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out), r16);
    } else {
        alignas(16) std::int16_t tail[8];
        _mm_store_si128(reinterpret_cast<__m128i*>(tail), r16);
        for (int k = 0; k < n; ++k) out[k] = tail[k];
    }
}

}  // namespace facecap::tracker::internal
#endif
