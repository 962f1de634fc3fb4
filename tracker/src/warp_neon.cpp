// NEON second pass of the fixed-point warp (aarch64 only): the same integer arithmetic, four pixels at a
// time.
#include "facecap/tracker/internal/warp_fixed_impl.hpp"

#if defined(__aarch64__)
#include "warp_sample_neon.hpp"

namespace facecap::tracker::internal {

int sample_block_neon(const FrameGeometry& g, const std::int32_t* xs, const std::int32_t* ys, int n,
                      std::int16_t* out, std::uint8_t* valid) {
    const NeonFrame f = neon_frame(g);
    uint32x4_t outside = vdupq_n_u32(0);
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        const int32x4_t x = vld1q_s32(xs + i), y = vld1q_s32(ys + i);
        const uint32x4_t in = neon_inside(f, x, y);
        outside = vsubq_u32(outside, vmvnq_u32(in));  // ~in is all ones (= -1) where outside
        vst1_s16(out + i, vreinterpret_s16_u16(neon_sample4(f, x, y)));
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
