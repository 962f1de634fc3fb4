// The fixed-point tracker's warps: the same integers as warp_fixed (bit-identical samples and out-of-frame
// count, no validity flags), laid out for speed. docs/warp.md, "The tracker's warps".
//   - warp_fixed_spans: span by span in mask order, the clamp and frame test hoisted to whole spans (or, by
//     SpanWarpPlan, to the whole warp); samplers: scalar, SSE2 (four pixels per pass), AVX2 gathers (eight).
//   - warp_fixed_triangles: triangle by triangle (TrianglePlan order), every span start computed in vector
//     lanes from its exact int64 products (AVX2 on x86-64, NEON on aarch64; a scalar version as reference).
//   - ViewWarp: the warp one ISA's tracker uses for one view, and the order of its samples.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/internal/kernels.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker::internal {

// A per-warp fast test for the common case of a face well inside the frame. Every LUT pixel's source
// coordinate is T = b0 v0 + b1 v1 + b2 v2 (its triangle's vertices, exact Q2.30 weights b = w + i gx,
// b2 = 1 - b0 - b1) up to the rounding of its span's start and steps (at most (length + 1) / 2 Q16 units).
// With every weight >= -e, at most two of them negative, T lies within 2 e W of the bounding box [X0, X0 + W]
// of all the clamped source vertices (per axis). So if that box, widened by 2 e W and the rounding bound,
// lies inside the clamp box, every span does and no span or pixel needs the frame test (same samples and
// count).
struct SpanWarpPlan {
    std::int64_t extrapolation_q30 = 0;  // e >= 0: minus the most negative weight over all span ends
    std::int32_t margin_q16 = 0;         // rounding bound: longest span / 2 + 1 Q16 units
    bool usable = false;                 // false: e > 2 (no exact int64 bound), or no spans
    static SpanWarpPlan build(const BaryLut& lut);
    // The test above for these source vertices (Q16.16, as the warps take them) in this frame.
    bool covers(const cv::Mat& frame, std::span<const std::int32_t> src_vertices_q16) const;
};

// Mask order; writes exactly lut.pixel_count() samples. isa: Sse2 samples with SSE2 (frames with a stride
// up to 32767 bytes, else scalar), Avx2 with AVX2 gathers, Scalar and Neon with scalar code. plan
// (optional, SpanWarpPlan::build(lut) of the same lut) skips the per-span test when it covers the face.
WarpResult warp_fixed_spans(const cv::Mat& frame, std::span<const std::int32_t> src_vertices_q16,
                            const BaryLut& lut, std::int16_t* out, Isa isa = Isa::Scalar,
                            const SpanWarpPlan* plan = nullptr);

// Triangle order: the mask pixels sorted by triangle (stable, so each triangle's pixels stay in mask order).
// Per sample, what its source coordinate needs: the Q2.30 start weights of its span and its index in the
// span; the coordinate is s2 + round((w0 d0 + w1 d1) / 2^30) + index * step (mod 2^32), which is
// warp_fixed's span start followed by `index` adds.
struct TrianglePlan {
    struct Run {
        int triangle = 0, first = 0, count = 0;  // samples [first, first + count) belong to `triangle`
    };
    static constexpr int kPad = 8;  // entries past the last sample (zeros): whole vectors may read them
    std::vector<int> order;         // sample k is mask pixel order[k]
    std::vector<std::int32_t> w0, w1, index;  // per sample, kPad more
    std::vector<Run> runs;                    // triangles with pixels, in order
    SpanWarpPlan span_plan;                   // the same lut's in-frame test
    static TrianglePlan build(const BaryLut& lut);
    int samples() const { return static_cast<int>(order.size()); }
};

// Samples in plan order (out[k] = warp_fixed's sample of mask pixel plan.order[k]); writes exactly
// lut.pixel_count() samples. isa: Avx2 (x86-64), Neon (aarch64) or Scalar (any CPU; Sse2 runs it too).
WarpResult warp_fixed_triangles(const cv::Mat& frame, std::span<const std::int32_t> src_vertices_q16,
                                const BaryLut& lut, const TrianglePlan& plan, std::int16_t* out,
                                Isa isa = Isa::Scalar);

// The warp of one view as the fixed tracker with this ISA's kernels runs it: triangle order with AVX2 and
// NEON, mask-order spans (with SpanWarpPlan) with Scalar and SSE2. The packed tables follow order().
class ViewWarp {
  public:
    ViewWarp(const BaryLut& lut, Isa isa);
    // lut: the one given to the constructor.
    WarpResult warp(const cv::Mat& frame, std::span<const std::int32_t> src_vertices_q16, const BaryLut& lut,
                    std::int16_t* out) const;
    // Sample k is mask pixel order()[k]; empty: mask order.
    std::span<const int> order() const {
        return triangles_ ? std::span<const int>(plan_.order) : std::span<const int>();
    }
    Isa isa() const { return isa_; }

  private:
    Isa isa_;
    bool triangles_;
    TrianglePlan plan_;
};

}  // namespace facecap::tracker::internal
