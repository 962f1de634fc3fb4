// Fixed-point warp: per-triangle affine steps from Q16.16 vertices, per-pixel adds, bilinear in integers.
#include <array>
#include <cmath>
#include <vector>

#include "facecap/tracker/internal/warp_fixed_impl.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker {

namespace {

using internal::FrameGeometry;
using internal::TriangleSetup;

int warp_scalar(const FrameGeometry& g, const TriangleSetup* setups, const BaryLut& lut, std::int16_t* out,
                std::uint8_t* valid) {
    int outside = 0;
    for (const LutSpan& span : lut.spans()) {
        const TriangleSetup& s = setups[span.triangle];
        std::int32_t x, y;
        internal::span_start(s, span, x, y);
        const int first = span.first_pixel;
        for (int i = 0; i < span.length; ++i) {
            const bool in = internal::inside_frame(g, x, y);
            outside += in ? 0 : 1;
            if (valid) valid[first + i] = in ? 1 : 0;
            out[first + i] = internal::sample_bilinear(g, x, y);
            x += s.step_x;
            y += s.step_y;
        }
    }
    return outside;
}

#if defined(__aarch64__)
constexpr int kBlock = 256;  // pixels per NEON block

// Pass 1 (scalar adds) fills a block of coordinates, pass 2 (NEON) samples them.
int warp_neon(const FrameGeometry& g, const TriangleSetup* setups, const BaryLut& lut, std::int16_t* out,
              std::uint8_t* valid) {
    alignas(16) std::int32_t xs[kBlock], ys[kBlock];
    int outside = 0, n = 0, done = 0;
    for (const LutSpan& span : lut.spans()) {
        const TriangleSetup& s = setups[span.triangle];
        std::int32_t x, y;
        internal::span_start(s, span, x, y);
        for (int i = 0; i < span.length; ++i) {
            xs[n] = x;
            ys[n] = y;
            x += s.step_x;
            y += s.step_y;
            if (++n == kBlock) {
                outside +=
                    internal::sample_block_neon(g, xs, ys, n, out + done, valid ? valid + done : nullptr);
                done += n;
                n = 0;
            }
        }
    }
    if (n > 0)
        outside += internal::sample_block_neon(g, xs, ys, n, out + done, valid ? valid + done : nullptr);
    return outside;
}
#endif

}  // namespace

const char* to_string(WarpStatus status) {
    switch (status) {
        case WarpStatus::Ok:
            return "ok";
        case WarpStatus::BadFrame:
            return "frame is not CV_8UC1 of 2x2 to 8192x8192 pixels";
        case WarpStatus::BadVertices:
            return "vertex count does not match the lookup table";
        case WarpStatus::KernelUnavailable:
            return "warp kernel not available on this CPU";
    }
    return "unknown warp status";
}

const char* to_string(WarpKernel kernel) {
    return kernel == WarpKernel::Neon ? "neon" : "scalar";
}

bool warp_kernel_available(WarpKernel kernel) {
#if defined(__aarch64__)
    (void)kernel;
    return true;
#else
    return kernel == WarpKernel::Scalar;
#endif
}

WarpKernel best_warp_kernel() {
#if defined(__aarch64__)
    return WarpKernel::Neon;
#else
    return WarpKernel::Scalar;
#endif
}

WarpResult warp_fixed(const cv::Mat& frame, std::span<const std::int32_t> src_vertices_q16,
                      const BaryLut& lut, std::int16_t* out, std::uint8_t* valid, WarpKernel kernel) {
    if (!warp_kernel_available(kernel)) return {WarpStatus::KernelUnavailable, 0};
    internal::TriangleSetups prepared;
    const WarpStatus status = prepared.prepare(frame, src_vertices_q16, lut);
    if (status != WarpStatus::Ok) return {status, 0};
    const TriangleSetup* setups = prepared.data();

    const FrameGeometry g = internal::frame_geometry(frame);
    WarpResult r;
#if defined(__aarch64__)
    if (kernel == WarpKernel::Neon) {
        r.out_of_frame = warp_neon(g, setups, lut, out, valid);
        return r;
    }
#endif
    r.out_of_frame = warp_scalar(g, setups, lut, out, valid);
    return r;
}

void vertices_to_q16(const Eigen::Matrix2Xd& vertices, std::span<std::int32_t> out) {
    if (out.size() != static_cast<std::size_t>(vertices.size()))
        throw std::invalid_argument("vertices_to_q16: output has the wrong size");
    for (Eigen::Index i = 0; i < vertices.size(); ++i) {
        double v = vertices.data()[i];
        if (std::isnan(v)) v = -kMaxVertexPx;
        v = std::clamp(v, -kMaxVertexPx, kMaxVertexPx);
        // llround without the libm call: |t| <= 2^29, so the truncation and the fraction are exact.
        const double t = v * 65536.0;
        std::int64_t r = static_cast<std::int64_t>(t);
        const double f = t - static_cast<double>(r);
        r += f >= 0.5 ? 1 : f <= -0.5 ? -1 : 0;
        out[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(r);
    }
}

std::vector<std::int32_t> vertices_to_q16(const Eigen::Matrix2Xd& vertices) {
    std::vector<std::int32_t> out(static_cast<std::size_t>(vertices.size()));
    vertices_to_q16(vertices, out);
    return out;
}

}  // namespace facecap::tracker
