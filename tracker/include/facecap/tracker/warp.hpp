// Warp kernels: sample a frame into the normalised face from the projected vertices (thesis 3.5.2).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/bary_lut.hpp"

namespace facecap::tracker {

// Fixed-point formats (docs/warp.md): vertices and source coordinates Q16.16 (int32), bilinear fractions
// 11 bits (truncated), output samples int16 = grey level x 16 (Q11.4, 0..4080, rounded half up).
inline constexpr int kVertexFracBits = 16;
inline constexpr int kBilinearBits = 11;
inline constexpr int kSampleFracBits = 4;
inline constexpr int kSampleScale = 1 << kSampleFracBits;
// Frames up to this size in each direction; vertices are clamped to +-kMaxVertexPx before the fixed warp.
inline constexpr int kMaxFrameSide = 8192;
inline constexpr double kMaxVertexPx = 8192.0;

enum class WarpKernel { Scalar, Neon };

enum class WarpStatus {
    Ok,
    BadFrame,           // not CV_8UC1, or smaller than 2 x 2 or larger than kMaxFrameSide
    BadVertices,        // vertex count does not match the LUT
    KernelUnavailable,  // WarpKernel::Neon on a CPU without it (anything but aarch64)
};

struct WarpResult {
    WarpStatus status = WarpStatus::Ok;
    // Samples whose source coordinate lay outside [0, cols-1] x [0, rows-1]; they were clamped to the border.
    int out_of_frame = 0;
    bool ok() const { return status == WarpStatus::Ok; }
};

const char* to_string(WarpStatus status);
const char* to_string(WarpKernel kernel);
bool warp_kernel_available(WarpKernel kernel);
// Neon on aarch64, Scalar elsewhere.
WarpKernel best_warp_kernel();

// Float references (double arithmetic, float output in grey levels). `out` and, if given, `valid` (1 = inside
// the frame, 0 = clamped) hold lut.pixel_count() values; src_vertices are image pixels (2 x N).
// Nearest neighbour as the thesis: the sample at (floor(x + 0.5), floor(y + 0.5)), clamped.
WarpResult warp_float_nearest(const cv::Mat& frame, const Eigen::Matrix2Xd& src_vertices, const BaryLut& lut,
                              float* out, std::uint8_t* valid = nullptr);
// Bilinear with the coordinate clamped to [0, cols-1] x [0, rows-1] (replicated border).
WarpResult warp_float_bilinear(const cv::Mat& frame, const Eigen::Matrix2Xd& src_vertices, const BaryLut& lut,
                               float* out, std::uint8_t* valid = nullptr);

// Fixed-point bilinear: src_vertices_q16 is 2 x N Q16.16, interleaved (x0, y0, x1, y1, ...); out holds
// lut.pixel_count() samples, grey x 16. Bit-identical between kernels and between x86-64 and aarch64.
WarpResult warp_fixed(const cv::Mat& frame, std::span<const std::int32_t> src_vertices_q16,
                      const BaryLut& lut, std::int16_t* out, std::uint8_t* valid = nullptr,
                      WarpKernel kernel = best_warp_kernel());

// Image pixels to Q16.16, rounded to nearest and clamped to +-kMaxVertexPx; NaN becomes -kMaxVertexPx, so
// samples from it count as out of frame.
void vertices_to_q16(const Eigen::Matrix2Xd& vertices, std::span<std::int32_t> out);
std::vector<std::int32_t> vertices_to_q16(const Eigen::Matrix2Xd& vertices);

}  // namespace facecap::tracker
