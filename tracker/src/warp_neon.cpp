// NEON second pass of the fixed-point warp (aarch64 only): the same integer arithmetic, four pixels at a
// time.
#include "facecap/tracker/internal/warp_fixed_impl.hpp"

#if defined(__aarch64__)
#include <arm_neon.h>

#include <cstring>

namespace facecap::tracker::internal {

int sample_block_neon(const FrameGeometry& g, const std::int32_t* xs, const std::int32_t* ys, int n,
                      std::int16_t* out, std::uint8_t* valid) {
    constexpr int kDrop = kVertexFracBits - kBilinearBits;
    constexpr std::uint32_t kOne = 1u << kBilinearBits;
    constexpr int kShift = 2 * kBilinearBits - kSampleFracBits;
    const int32x4_t zero = vdupq_n_s32(0);
    const int32x4_t xmax = vdupq_n_s32(g.xmax_q), ymax = vdupq_n_s32(g.ymax_q);
    const int32x4_t xclamp = vdupq_n_s32(g.xclamp_q), yclamp = vdupq_n_s32(g.yclamp_q);
    const int32x4_t stride = vdupq_n_s32(static_cast<std::int32_t>(g.stride));
    const uint32x4_t frac_mask = vdupq_n_u32(kOne - 1), one = vdupq_n_u32(kOne),
                     byte_mask = vdupq_n_u32(0xff);
    uint32x4_t outside = vdupq_n_u32(0);
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        int32x4_t x = vld1q_s32(xs + i), y = vld1q_s32(ys + i);
        const uint32x4_t in = vandq_u32(vandq_u32(vcgeq_s32(x, zero), vcleq_s32(x, xmax)),
                                        vandq_u32(vcgeq_s32(y, zero), vcleq_s32(y, ymax)));
        outside = vsubq_u32(outside, vmvnq_u32(in));  // ~in is all ones (= -1) where outside
        x = vmaxq_s32(vminq_s32(x, xclamp), zero);
        y = vmaxq_s32(vminq_s32(y, yclamp), zero);
        const uint32x4_t fx = vandq_u32(vreinterpretq_u32_s32(vshrq_n_s32(x, kDrop)), frac_mask);
        const uint32x4_t fy = vandq_u32(vreinterpretq_u32_s32(vshrq_n_s32(y, kDrop)), frac_mask);
        const int32x4_t offset = vmlaq_s32(vshrq_n_s32(x, 16), vshrq_n_s32(y, 16), stride);
        // Gather: one 16-bit load gives a pixel and its right neighbour (little endian: left in the low
        // byte).
        alignas(8) std::uint16_t top[4], bottom[4];
        const std::int32_t o[4] = {vgetq_lane_s32(offset, 0), vgetq_lane_s32(offset, 1),
                                   vgetq_lane_s32(offset, 2), vgetq_lane_s32(offset, 3)};
        for (int k = 0; k < 4; ++k) {
            std::memcpy(&top[k], g.base + o[k], 2);
            std::memcpy(&bottom[k], g.base + o[k] + g.stride, 2);
        }
        const uint32x4_t t = vmovl_u16(vld1_u16(top)), b = vmovl_u16(vld1_u16(bottom));
        const uint32x4_t wx0 = vsubq_u32(one, fx), wy0 = vsubq_u32(one, fy);
        const uint32x4_t tv = vmlaq_u32(vmulq_u32(vandq_u32(t, byte_mask), wx0), vshrq_n_u32(t, 8), fx);
        const uint32x4_t bv = vmlaq_u32(vmulq_u32(vandq_u32(b, byte_mask), wx0), vshrq_n_u32(b, 8), fx);
        const uint32x4_t v = vmlaq_u32(vmulq_u32(tv, wy0), bv, fy);
        const uint16x4_t res = vmovn_u32(vrshrq_n_u32(v, kShift));
        vst1_s16(out + i, vreinterpret_s16_u16(res));
        if (valid) {
            const uint16x4_t in16 = vmovn_u32(vandq_u32(in, vdupq_n_u32(1)));
            valid[i] = static_cast<std::uint8_t>(vget_lane_u16(in16, 0));
            valid[i + 1] = static_cast<std::uint8_t>(vget_lane_u16(in16, 1));
            valid[i + 2] = static_cast<std::uint8_t>(vget_lane_u16(in16, 2));
            valid[i + 3] = static_cast<std::uint8_t>(vget_lane_u16(in16, 3));
        }
    }
    int count = static_cast<int>(vaddvq_u32(outside));
    for (; i < n; ++i) {
        const bool in = inside_frame(g, xs[i], ys[i]);
        count += in ? 0 : 1;
        if (valid) valid[i] = in ? 1 : 0;
        out[i] = sample_bilinear(g, xs[i], ys[i]);
    }
    return count;
}

}  // namespace facecap::tracker::internal
#endif
