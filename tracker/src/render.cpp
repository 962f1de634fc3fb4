// Renderer of the textured mesh: exact rasterisation in the image, bilinear texture lookup, optional
// z-buffer.
#include "facecap/tracker/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "facecap/tracker/internal/raster.hpp"

namespace facecap::tracker {

namespace {

double texture_bilinear(const cv::Mat& tex, double u, double v) {
    u = std::clamp(u, 0.0, static_cast<double>(tex.cols - 1));
    v = std::clamp(v, 0.0, static_cast<double>(tex.rows - 1));
    const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
    const int x1 = std::min(x0 + 1, tex.cols - 1), y1 = std::min(y0 + 1, tex.rows - 1);
    const double fx = u - x0, fy = v - y0;
    const double top = (1 - fx) * tex.at<std::uint8_t>(y0, x0) + fx * tex.at<std::uint8_t>(y0, x1);
    const double bottom = (1 - fx) * tex.at<std::uint8_t>(y1, x0) + fx * tex.at<std::uint8_t>(y1, x1);
    return (1 - fy) * top + fy * bottom;
}

}  // namespace

RenderStats render_face(const cv::Mat& texture, const NormalizedFace& face,
                        const Eigen::Matrix2Xd& image_vertices, cv::Mat& frame,
                        std::span<const double> vertex_depth) {
    if (texture.type() != CV_8UC1 || texture.cols != face.width() || texture.rows != face.height())
        throw std::invalid_argument("render_face: texture must be CV_8UC1 of " +
                                    std::to_string(face.width()) + "x" + std::to_string(face.height()) +
                                    " (the normalised face)");
    if (frame.type() != CV_8UC1 || frame.empty())
        throw std::invalid_argument("render_face: frame must be CV_8UC1");
    if (image_vertices.cols() != face.vertex_count())
        throw std::invalid_argument("render_face: expected " + std::to_string(face.vertex_count()) +
                                    " image vertices, got " + std::to_string(image_vertices.cols()));
    if (!vertex_depth.empty() && vertex_depth.size() != static_cast<std::size_t>(face.vertex_count()))
        throw std::invalid_argument("render_face: expected one depth per vertex");

    std::vector<double> zbuf;
    if (!vertex_depth.empty())
        zbuf.assign(static_cast<std::size_t>(frame.rows) * static_cast<std::size_t>(frame.cols),
                    std::numeric_limits<double>::infinity());
    const Eigen::Matrix2Xd& nv = face.vertices();
    // Overlay (eyeball) triangles are drawn second and only where no skin triangle drew, as in the LUT.
    bool any_overlay = false;
    for (int k = 0; k < face.triangle_count(); ++k) any_overlay = any_overlay || face.is_overlay(k);
    std::vector<std::uint8_t> skin_drawn;
    if (any_overlay)
        skin_drawn.assign(static_cast<std::size_t>(frame.rows) * static_cast<std::size_t>(frame.cols), 0);
    RenderStats stats;
    for (int pass = 0; pass < (any_overlay ? 2 : 1); ++pass)
        for (int k = 0; k < face.triangle_count(); ++k) {
            if (any_overlay && face.is_overlay(k) != (pass == 1)) continue;
            const Triangle& t = face.triangles()[static_cast<std::size_t>(k)];
            internal::RasterTriangle rt{};
            bool usable = true;
            for (int i = 0; i < 3; ++i) {
                const double x = image_vertices(0, t[static_cast<std::size_t>(i)]);
                const double y = image_vertices(1, t[static_cast<std::size_t>(i)]);
                if (!(std::abs(x) <= kMaxRenderPx && std::abs(y) <= kMaxRenderPx)) usable = false;
                if (usable) {
                    rt.x[i] = internal::to_q16(x);
                    rt.y[i] = internal::to_q16(y);
                }
            }
            if (!usable) continue;
            const std::int64_t area2_q = rt.area2();
            if (area2_q <=
                0) {  // winding flipped relative to the normalised face: seen from behind (or edge-on)
                ++stats.culled_triangles;
                continue;
            }
            const double area2 = static_cast<double>(area2_q);
            internal::rasterize(
                rt, frame.cols, frame.rows,
                [&](int x, int y, std::int64_t e0, std::int64_t e1, std::int64_t e2) {
                    const double w0 = static_cast<double>(e0) / area2, w1 = static_cast<double>(e1) / area2,
                                 w2 = static_cast<double>(e2) / area2;
                    const std::size_t at =
                        static_cast<std::size_t>(y) * static_cast<std::size_t>(frame.cols) +
                        static_cast<std::size_t>(x);
                    if (any_overlay) {
                        if (pass == 1 && skin_drawn[at]) return;
                        if (pass == 0) skin_drawn[at] = 1;
                    }
                    if (!zbuf.empty()) {
                        const double z = w0 * vertex_depth[static_cast<std::size_t>(t[0])] +
                                         w1 * vertex_depth[static_cast<std::size_t>(t[1])] +
                                         w2 * vertex_depth[static_cast<std::size_t>(t[2])];
                        double& zb = zbuf[at];
                        if (!(z < zb)) return;
                        zb = z;
                    }
                    const double u = w0 * nv(0, t[0]) + w1 * nv(0, t[1]) + w2 * nv(0, t[2]);
                    const double v = w0 * nv(1, t[0]) + w1 * nv(1, t[1]) + w2 * nv(1, t[2]);
                    const double value = texture_bilinear(texture, u, v);
                    frame.at<std::uint8_t>(y, x) =
                        static_cast<std::uint8_t>(std::clamp(std::floor(value + 0.5), 0.0, 255.0));
                    ++stats.pixels;
                });
        }
    return stats;
}

Eigen::VectorXd posed_depth(const Eigen::Matrix3Xd& g, const Pose& pose) {
    const Eigen::Matrix3d mr = mirror_matrix() * rotation_matrix(pose.rx, pose.ry, pose.rz);
    return pose.scale * (mr.row(2) * g).transpose();
}

cv::Mat render_synthetic_frame(const cv::Mat& texture, const NormalizedFace& face, const ShapedModel& shaped,
                               const FaceParams& params, const cv::Mat& background) {
    if (background.type() != CV_8UC1 || background.empty())
        throw std::invalid_argument("render_synthetic_frame: background must be a CV_8UC1 image");
    const Eigen::Matrix3Xd g = shaped.deform(params.alpha);
    const Eigen::Matrix2Xd v = project_weak(g, params.pose);
    const Eigen::VectorXd depth = posed_depth(g, params.pose);
    cv::Mat frame = background.clone();
    render_face(texture, face, v, frame,
                std::span<const double>(depth.data(), static_cast<std::size_t>(depth.size())));
    return frame;
}

}  // namespace facecap::tracker
