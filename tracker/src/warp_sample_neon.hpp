// The NEON bilinear sampler shared by warp_fixed's NEON kernel and the triangle warp (aarch64): the integer
// arithmetic of internal::sample_bilinear, four coordinates at a time.
#pragma once

#if defined(__aarch64__)
#include <arm_neon.h>

#include <cstring>

#include "facecap/tracker/internal/warp_fixed_impl.hpp"

namespace facecap::tracker::internal {

struct NeonFrame {
    const std::uint8_t* base;
    std::ptrdiff_t stride;
    int32x4_t xmax, ymax, xclamp, yclamp, stride_v;
};

inline NeonFrame neon_frame(const FrameGeometry& g) {
    return {g.base,
            g.stride,
            vdupq_n_s32(g.xmax_q),
            vdupq_n_s32(g.ymax_q),
            vdupq_n_s32(g.xclamp_q),
            vdupq_n_s32(g.yclamp_q),
            vdupq_n_s32(static_cast<std::int32_t>(g.stride))};
}

// All ones in the lanes whose (unclamped) coordinate lies inside the frame.
inline uint32x4_t neon_inside(const NeonFrame& f, int32x4_t x, int32x4_t y) {
    const int32x4_t zero = vdupq_n_s32(0);
    return vandq_u32(vandq_u32(vcgeq_s32(x, zero), vcleq_s32(x, f.xmax)),
                     vandq_u32(vcgeq_s32(y, zero), vcleq_s32(y, f.ymax)));
}

// Four samples (0..4080) at coordinates clamped to the clamp box here.
inline uint16x4_t neon_sample4(const NeonFrame& f, int32x4_t x, int32x4_t y) {
    constexpr int kDrop = kVertexFracBits - kBilinearBits;
    constexpr std::uint32_t kOne = 1u << kBilinearBits;
    constexpr int kShift = 2 * kBilinearBits - kSampleFracBits;
    const int32x4_t zero = vdupq_n_s32(0);
    x = vmaxq_s32(vminq_s32(x, f.xclamp), zero);
    y = vmaxq_s32(vminq_s32(y, f.yclamp), zero);
    const uint32x4_t frac_mask = vdupq_n_u32(kOne - 1), one = vdupq_n_u32(kOne), byte_mask = vdupq_n_u32(0xff);
    const uint32x4_t fx = vandq_u32(vreinterpretq_u32_s32(vshrq_n_s32(x, kDrop)), frac_mask);
    const uint32x4_t fy = vandq_u32(vreinterpretq_u32_s32(vshrq_n_s32(y, kDrop)), frac_mask);
    const int32x4_t offset = vmlaq_s32(vshrq_n_s32(x, 16), vshrq_n_s32(y, 16), f.stride_v);
    // Gather: one 16-bit load gives a pixel and its right neighbour (little endian: left in the low byte).
    const std::uint8_t* p0 = f.base + vgetq_lane_s32(offset, 0);
    const std::uint8_t* p1 = f.base + vgetq_lane_s32(offset, 1);
    const std::uint8_t* p2 = f.base + vgetq_lane_s32(offset, 2);
    const std::uint8_t* p3 = f.base + vgetq_lane_s32(offset, 3);
    std::uint16_t v[8];
    std::memcpy(&v[0], p0, 2);
    std::memcpy(&v[1], p1, 2);
    std::memcpy(&v[2], p2, 2);
    std::memcpy(&v[3], p3, 2);
    std::memcpy(&v[4], p0 + f.stride, 2);
    std::memcpy(&v[5], p1 + f.stride, 2);
    std::memcpy(&v[6], p2 + f.stride, 2);
    std::memcpy(&v[7], p3 + f.stride, 2);
    const uint16x8_t tb = vld1q_u16(v);
    const uint32x4_t t = vmovl_u16(vget_low_u16(tb)), b = vmovl_high_u16(tb);
    const uint32x4_t wx0 = vsubq_u32(one, fx), wy0 = vsubq_u32(one, fy);
    const uint32x4_t tv = vmlaq_u32(vmulq_u32(vandq_u32(t, byte_mask), wx0), vshrq_n_u32(t, 8), fx);
    const uint32x4_t bv = vmlaq_u32(vmulq_u32(vandq_u32(b, byte_mask), wx0), vshrq_n_u32(b, 8), fx);
    return vmovn_u32(vrshrq_n_u32(vmlaq_u32(vmulq_u32(tv, wy0), bv, fy), kShift));  // rounded half up
}

}  // namespace facecap::tracker::internal
#endif
