// Barycentric lookup table: per mask pixel triangle and weights (double), row spans with Q2.30 weights.
#include "facecap/tracker/bary_lut.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "facecap/tracker/internal/raster.hpp"

namespace facecap::tracker {

namespace {

std::int32_t to_q30(double w) {
    return static_cast<std::int32_t>(std::llround(std::ldexp(w, kLutWeightBits)));
}

}  // namespace

BaryLut BaryLut::build(const NormalizedFace& face) {
    if (face.triangle_count() > 65535)
        throw std::invalid_argument("too many triangles for a 16-bit triangle id");
    if (face.width() > 32767 || face.height() > 32767)
        throw std::invalid_argument("normalised face too large");
    BaryLut lut;
    lut.width_ = face.width();
    lut.height_ = face.height();
    lut.vertex_count_ = face.vertex_count();
    const Eigen::Matrix2Xd& v = face.vertices();

    // Integer triangles (the vertices are on the Q16.16 grid, so these are exact).
    std::vector<internal::RasterTriangle> rts(static_cast<std::size_t>(face.triangle_count()));
    for (int k = 0; k < face.triangle_count(); ++k) {
        const Triangle& t = face.triangles()[static_cast<std::size_t>(k)];
        auto& rt = rts[static_cast<std::size_t>(k)];
        for (int i = 0; i < 3; ++i) {
            rt.x[i] = internal::to_q16(v(0, t[static_cast<std::size_t>(i)]));
            rt.y[i] = internal::to_q16(v(1, t[static_cast<std::size_t>(i)]));
        }
    }
    // Weight of vertex i at pixel (x, y) = edge function opposite i / area2, exact integers divided once.
    auto weights = [&](int k, int x, int y) {
        const auto& t = rts[static_cast<std::size_t>(k)];
        const std::int64_t qx = std::int64_t{x} << 16, qy = std::int64_t{y} << 16;
        std::array<double, 3> w{};
        const double area2 = static_cast<double>(t.area2());
        for (int e = 0; e < 3; ++e) {
            const int i = (e + 1) % 3, j = (e + 2) % 3;
            const std::int64_t ev = (t.x[j] - t.x[i]) * (qy - t.y[i]) - (t.y[j] - t.y[i]) * (qx - t.x[i]);
            w[static_cast<std::size_t>(e)] = static_cast<double>(ev) / area2;
        }
        return w;
    };

    const cv::Mat& owner = face.owner();
    std::vector<int> longest_span(static_cast<std::size_t>(face.triangle_count()), 0);
    for (int y = 0; y < owner.rows; ++y) {
        for (int x = 0; x < owner.cols;) {
            const int k = owner.at<std::int16_t>(y, x);
            if (k < 0) {
                ++x;
                continue;
            }
            LutSpan s;
            s.y = static_cast<std::int16_t>(y);
            s.x_begin = static_cast<std::int16_t>(x);
            s.triangle = static_cast<std::uint16_t>(k);
            s.first_pixel = static_cast<std::int32_t>(lut.pixel_xy_.size());
            const auto w = weights(k, x, y);
            s.w0_q30 = to_q30(w[0]);
            s.w1_q30 = to_q30(w[1]);
            while (x < owner.cols && owner.at<std::int16_t>(y, x) == k) {
                lut.pixel_xy_.push_back({static_cast<std::int16_t>(x), static_cast<std::int16_t>(y)});
                lut.pixel_triangle_.push_back(static_cast<std::uint16_t>(k));
                lut.pixel_weights_.push_back(weights(k, x, y));
                ++x;
            }
            s.length = static_cast<std::int16_t>(x - s.x_begin);
            longest_span[static_cast<std::size_t>(k)] =
                std::max(longest_span[static_cast<std::size_t>(k)], int{s.length});
            lut.spans_.push_back(s);
        }
    }

    for (int k = 0; k < face.triangle_count(); ++k) {
        LutTriangle lt;
        lt.vertices = face.triangles()[static_cast<std::size_t>(k)];
        // d w_i / dx = -(dy of the edge opposite i) / area2, in pixels (the Q16 scales cancel but one).
        const auto& t = rts[static_cast<std::size_t>(k)];
        const double area2 = static_cast<double>(t.area2());
        if (longest_span[static_cast<std::size_t>(k)] >= 2 && area2 > 0) {
            // Two pixels of one span both have weights in [0, 1], so |gx| <= 1 / (span - 1) <= 1: fits Q2.30.
            for (int e = 0; e < 2; ++e) {
                const int i = (e + 1) % 3, j = (e + 2) % 3;
                lt.gx_q30[static_cast<std::size_t>(e)] =
                    to_q30(-static_cast<double>(t.y[j] - t.y[i]) * 65536.0 / area2);
            }
            lt.gx_q30[2] = -lt.gx_q30[0] - lt.gx_q30[1];
        }
        lut.triangles_.push_back(lt);
    }
    return lut;
}

cv::Mat BaryLut::to_image(std::span<const float> samples, float background) const {
    if (samples.size() != pixel_xy_.size())
        throw std::invalid_argument("expected " + std::to_string(pixel_xy_.size()) + " samples, got " +
                                    std::to_string(samples.size()));
    cv::Mat img(height_, width_, CV_32FC1, cv::Scalar(background));
    for (std::size_t i = 0; i < samples.size(); ++i)
        img.at<float>(pixel_xy_[i][1], pixel_xy_[i][0]) = samples[i];
    return img;
}

std::vector<float> BaryLut::from_image(const cv::Mat& image) const {
    if (image.rows != height_ || image.cols != width_ || image.channels() != 1)
        throw std::invalid_argument("expected a single-channel " + std::to_string(width_) + "x" +
                                    std::to_string(height_) + " image");
    cv::Mat f;
    image.convertTo(f, CV_32F);
    std::vector<float> out(pixel_xy_.size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = f.at<float>(pixel_xy_[i][1], pixel_xy_[i][0]);
    return out;
}

}  // namespace facecap::tracker
