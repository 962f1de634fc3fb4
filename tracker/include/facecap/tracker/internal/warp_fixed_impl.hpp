// Shared integer pieces of the fixed-point warp: triangle setup, span coordinates, the scalar bilinear
// sample.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker::internal {

// Per triangle and iteration: source coordinate of vertex 2 and the differences to vertices 0 and 1 (Q16.16),
// and the per-pixel step in +x of the source coordinate (Q16.16).
struct TriangleSetup {
    std::int32_t x2, y2, dx0, dy0, dx1, dy1, step_x, step_y;
};

// Everything but the samples: frame geometry in Q16.16.
struct FrameGeometry {
    const std::uint8_t* base;
    std::ptrdiff_t stride;
    std::int32_t xmax_q;  // (cols - 1) << 16: larger coordinates are out of frame
    std::int32_t ymax_q;
    std::int32_t xclamp_q;  // xmax_q - 1: clamped coordinates keep x0 + 1 inside the frame
    std::int32_t yclamp_q;
};

inline constexpr std::int32_t kVertexClampQ = std::int32_t{8192} << 16;

// Round-half-up of v / 2^30 (arithmetic shift: floor).
inline std::int32_t round_q30(std::int64_t v) {
    return static_cast<std::int32_t>((v + (std::int64_t{1} << 29)) >> 30);
}

inline std::int32_t clamp_vertex(std::int32_t v) {
    return std::clamp(v, -kVertexClampQ, kVertexClampQ);
}

inline TriangleSetup setup_triangle(const LutTriangle& t, std::span<const std::int32_t> v) {
    const auto sx = [&](int i) {
        return clamp_vertex(v[2 * static_cast<std::size_t>(t.vertices[static_cast<std::size_t>(i)])]);
    };
    const auto sy = [&](int i) {
        return clamp_vertex(v[2 * static_cast<std::size_t>(t.vertices[static_cast<std::size_t>(i)]) + 1]);
    };
    TriangleSetup s;
    s.x2 = sx(2);
    s.y2 = sy(2);
    s.dx0 = sx(0) - s.x2;  // |d| <= 2^30: vertices are clamped to +-2^29
    s.dy0 = sy(0) - s.y2;
    s.dx1 = sx(1) - s.x2;
    s.dy1 = sy(1) - s.y2;
    const std::int64_t g0 = t.gx_q30[0], g1 = t.gx_q30[1];
    s.step_x = round_q30(g0 * s.dx0 + g1 * s.dx1);
    s.step_y = round_q30(g0 * s.dy0 + g1 * s.dy1);
    return s;
}

// Source coordinate of a span's first pixel.
inline void span_start(const TriangleSetup& s, const LutSpan& span, std::int32_t& x, std::int32_t& y) {
    const std::int64_t w0 = span.w0_q30, w1 = span.w1_q30;
    x = s.x2 + round_q30(w0 * s.dx0 + w1 * s.dx1);
    y = s.y2 + round_q30(w0 * s.dy0 + w1 * s.dy1);
}

inline bool inside_frame(const FrameGeometry& g, std::int32_t x, std::int32_t y) {
    return x >= 0 && x <= g.xmax_q && y >= 0 && y <= g.ymax_q;
}

// Bilinear sample at a Q16.16 coordinate, clamped; grey x 16, rounded half up.
inline std::int16_t sample_bilinear(const FrameGeometry& g, std::int32_t x, std::int32_t y) {
    x = std::clamp(x, 0, g.xclamp_q);
    y = std::clamp(y, 0, g.yclamp_q);
    constexpr int kDrop = kVertexFracBits - kBilinearBits;
    constexpr std::int32_t kOne = std::int32_t{1} << kBilinearBits;
    const std::int32_t fx = (x >> kDrop) & (kOne - 1), fy = (y >> kDrop) & (kOne - 1);
    const std::uint8_t* p = g.base + static_cast<std::ptrdiff_t>(y >> 16) * g.stride + (x >> 16);
    const std::int32_t top = p[0] * (kOne - fx) + p[1] * fx;
    const std::int32_t bottom = p[g.stride] * (kOne - fx) + p[g.stride + 1] * fx;
    const std::int32_t v = top * (kOne - fy) + bottom * fy;  // <= 255 * 2^22
    constexpr int kShift = 2 * kBilinearBits - kSampleFracBits;
    return static_cast<std::int16_t>((v + (1 << (kShift - 1))) >> kShift);
}

// The frames every fixed-point warp accepts (else WarpStatus::BadFrame).
inline bool warp_frame_ok(const cv::Mat& frame) {
    return frame.type() == CV_8UC1 && frame.dims == 2 && frame.cols >= 2 && frame.rows >= 2 &&
           frame.cols <= kMaxFrameSide && frame.rows <= kMaxFrameSide &&
           static_cast<double>(frame.step[0]) * frame.rows < 2147483647.0;
}

inline FrameGeometry frame_geometry(const cv::Mat& frame) {
    FrameGeometry g;
    g.base = frame.ptr<std::uint8_t>(0);
    g.stride = static_cast<std::ptrdiff_t>(frame.step[0]);
    g.xmax_q = (frame.cols - 1) << 16;
    g.ymax_q = (frame.rows - 1) << 16;
    g.xclamp_q = g.xmax_q - 1;
    g.yclamp_q = g.ymax_q - 1;
    return g;
}

// One warp's per-triangle setup (the affine steps from the Q16.16 vertices), on the stack for up to
// kStackTriangles triangles. Shared by warp_fixed and the tracker's span warp.
class TriangleSetups {
  public:
    static constexpr int kStackTriangles = 512;
    TriangleSetups() = default;
    TriangleSetups(const TriangleSetups&) = delete;
    TriangleSetups& operator=(const TriangleSetups&) = delete;

    // Checks the frame and the vertex count as every warp reports them, then sets up every triangle.
    WarpStatus prepare(const cv::Mat& frame, std::span<const std::int32_t> v, const BaryLut& lut) {
        if (!warp_frame_ok(frame)) return WarpStatus::BadFrame;
        if (v.size() != 2 * static_cast<std::size_t>(lut.vertex_count())) return WarpStatus::BadVertices;
        if (lut.triangle_count() > kStackTriangles) {
            heap_.resize(static_cast<std::size_t>(lut.triangle_count()));
            p_ = heap_.data();
        }
        const auto tris = lut.triangles();
        for (std::size_t t = 0; t < tris.size(); ++t) p_[t] = setup_triangle(tris[t], v);
        return WarpStatus::Ok;
    }
    const TriangleSetup* data() const { return p_; }

  private:
    std::array<TriangleSetup, kStackTriangles> stack_;
    std::vector<TriangleSetup> heap_;
    TriangleSetup* p_ = stack_.data();
};

// The NEON second pass; defined only on aarch64.
int sample_block_neon(const FrameGeometry& g, const std::int32_t* xs, const std::int32_t* ys, int n,
                      std::int16_t* out, std::uint8_t* valid);

}  // namespace facecap::tracker::internal
