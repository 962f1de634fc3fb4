// The barycentric lookup table of a normalised face (thesis 3.5): per mask pixel its triangle and weights.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/normalized_face.hpp"

namespace facecap::tracker {

// Fixed-point weights are Q2.30 (1.0 = 2^30) in int32.
inline constexpr int kLutWeightBits = 30;
inline constexpr std::int32_t kLutWeightOne = std::int32_t{1} << kLutWeightBits;

// A run of mask pixels on one row owned by one triangle; mask pixels are numbered row-major.
struct LutSpan {
    std::int16_t y = 0;
    std::int16_t x_begin = 0;
    std::int16_t length = 0;
    std::uint16_t triangle = 0;    // local triangle index (NormalizedFace::triangles())
    std::int32_t first_pixel = 0;  // mask index of the span's first pixel
    // Weights of vertices 0 and 1 at the first pixel, Q2.30; vertex 2's is kLutWeightOne - w0 - w1.
    std::int32_t w0_q30 = 0, w1_q30 = 0;
};

struct LutTriangle {
    Triangle vertices{};  // model vertex indices, oriented as NormalizedFace::triangles()
    // Change of each weight per pixel step in +x, Q2.30, gx[2] = -gx[0] - gx[1] exactly. Zero for a triangle
    // whose spans are all one pixel long (the step is never taken, and a sliver's gradient may be huge).
    std::array<std::int32_t, 3> gx_q30{};
};

class BaryLut {
  public:
    // Computed once per normalised face from its owner raster.
    static BaryLut build(const NormalizedFace& face);

    int width() const { return width_; }
    int height() const { return height_; }
    int vertex_count() const { return vertex_count_; }
    int pixel_count() const { return static_cast<int>(pixel_xy_.size()); }
    int triangle_count() const { return static_cast<int>(triangles_.size()); }

    std::span<const LutSpan> spans() const { return spans_; }
    std::span<const LutTriangle> triangles() const { return triangles_; }
    // Per mask pixel (row-major): its (x, y) in the normalised image, triangle, and exact weights (double).
    std::span<const std::array<std::int16_t, 2>> pixel_xy() const { return pixel_xy_; }
    std::span<const std::uint16_t> pixel_triangle() const { return pixel_triangle_; }
    std::span<const std::array<double, 3>> pixel_weights() const { return pixel_weights_; }

    // Mask-ordered samples <-> width x height images (CV_32FC1 out, any single-channel image in).
    cv::Mat to_image(std::span<const float> samples, float background = 0) const;
    std::vector<float> from_image(const cv::Mat& image) const;

  private:
    int width_ = 0, height_ = 0, vertex_count_ = 0;
    std::vector<LutSpan> spans_;
    std::vector<LutTriangle> triangles_;
    std::vector<std::array<std::int16_t, 2>> pixel_xy_;
    std::vector<std::uint16_t> pixel_triangle_;
    std::vector<std::array<double, 3>> pixel_weights_;
};

}  // namespace facecap::tracker
