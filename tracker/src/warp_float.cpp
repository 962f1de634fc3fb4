// Float reference warps (double arithmetic): nearest neighbour as the thesis, and bilinear.
#include <algorithm>
#include <cmath>

#include "facecap/tracker/warp.hpp"

namespace facecap::tracker {

namespace {

template <class Sample>
WarpResult warp_reference(const cv::Mat& frame, const Eigen::Matrix2Xd& src, const BaryLut& lut, float* out,
                          std::uint8_t* valid, Sample&& sample) {
    if (frame.type() != CV_8UC1 || frame.dims != 2 || frame.cols < 2 || frame.rows < 2 ||
        frame.cols > kMaxFrameSide || frame.rows > kMaxFrameSide)
        return {WarpStatus::BadFrame, 0};
    if (src.cols() != lut.vertex_count()) return {WarpStatus::BadVertices, 0};
    const double xmax = frame.cols - 1, ymax = frame.rows - 1;
    const auto tris = lut.triangles();
    const auto tri_of = lut.pixel_triangle();
    const auto weights = lut.pixel_weights();
    WarpResult r;
    for (int i = 0; i < lut.pixel_count(); ++i) {
        const Triangle& t = tris[tri_of[static_cast<std::size_t>(i)]].vertices;
        const auto& w = weights[static_cast<std::size_t>(i)];
        const double x = w[0] * src(0, t[0]) + w[1] * src(0, t[1]) + w[2] * src(0, t[2]);
        const double y = w[0] * src(1, t[0]) + w[1] * src(1, t[1]) + w[2] * src(1, t[2]);
        const bool in = x >= 0 && x <= xmax && y >= 0 && y <= ymax;  // false for NaN
        r.out_of_frame += in ? 0 : 1;
        if (valid) valid[i] = in ? 1 : 0;
        const double xc = std::isnan(x) ? 0.0 : std::clamp(x, 0.0, xmax);
        const double yc = std::isnan(y) ? 0.0 : std::clamp(y, 0.0, ymax);
        out[i] = static_cast<float>(sample(xc, yc));
    }
    return r;
}

}  // namespace

WarpResult warp_float_nearest(const cv::Mat& frame, const Eigen::Matrix2Xd& src_vertices, const BaryLut& lut,
                              float* out, std::uint8_t* valid) {
    return warp_reference(frame, src_vertices, lut, out, valid, [&](double x, double y) {
        const int ix = static_cast<int>(std::floor(x + 0.5)), iy = static_cast<int>(std::floor(y + 0.5));
        return static_cast<double>(frame.at<std::uint8_t>(iy, ix));
    });
}

WarpResult warp_float_bilinear(const cv::Mat& frame, const Eigen::Matrix2Xd& src_vertices, const BaryLut& lut,
                               float* out, std::uint8_t* valid) {
    return warp_reference(frame, src_vertices, lut, out, valid, [&](double x, double y) {
        const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
        const int x1 = std::min(x0 + 1, frame.cols - 1), y1 = std::min(y0 + 1, frame.rows - 1);
        const double fx = x - x0, fy = y - y0;
        const double top = (1 - fx) * frame.at<std::uint8_t>(y0, x0) + fx * frame.at<std::uint8_t>(y0, x1);
        const double bottom = (1 - fx) * frame.at<std::uint8_t>(y1, x0) + fx * frame.at<std::uint8_t>(y1, x1);
        return (1 - fy) * top + fy * bottom;
    });
}

}  // namespace facecap::tracker
