// Chessboard frames rendered through a known camera and lens distortion, for the lens-calibration tests
// (`facecap calibrate` on files and on a training take the daemon recorded).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/board/calibration.hpp"

namespace facecap::test {

// The truth: a wide lens with strong barrel distortion (k1 -0.28), 640x480.
inline facecap::board::Calibration true_camera() {
    facecap::board::Calibration c;
    c.image_size = {640, 480};
    c.fc = {520.0, 522.0};
    c.cc = {318.5, 243.2};
    c.kc = {-0.28, 0.09, 0.0012, -0.0008, 0.0};
    return c;
}

inline cv::Matx33d chessboard_rotation(double ax, double ay, double az) {
    const double d = CV_PI / 180;
    const double cx = std::cos(ax * d), sx = std::sin(ax * d), cy = std::cos(ay * d), sy = std::sin(ay * d),
                 cz = std::cos(az * d), sz = std::sin(az * d);
    const cv::Matx33d rx(1, 0, 0, 0, cx, -sx, 0, sx, cx), ry(cy, 0, sy, 0, 1, 0, -sy, 0, cy),
        rz(cz, -sz, 0, sz, cz, 0, 0, 0, 1);
    return rx * ry * rz;
}

// Renders frames of a 9x6-inner-corner board (30 mm squares, a white margin of one square) seen through the
// camera: each output pixel's 2x2 subsamples are undistorted, cast as rays and intersected with the board.
class ChessboardRenderer {
  public:
    explicit ChessboardRenderer(const facecap::board::Calibration& cam) : cam_(cam) {
        const cv::Size s = cam.image_size;
        rays_.resize(static_cast<std::size_t>(s.area()) * 4);
        for (int v = 0; v < s.height; ++v)
            for (int u = 0; u < s.width; ++u)
                for (int k = 0; k < 4; ++k) {
                    const cv::Point2d d(u - 0.25 + 0.5 * (k % 2), v - 0.25 + 0.5 * (k / 2));
                    const cv::Point2d ideal = cam.undistort_pixel(d, 40);
                    const double yn = (ideal.y - cam.cc[1]) / cam.fc[1];
                    const double xn = (ideal.x - cam.cc[0]) / cam.fc[0];
                    rays_[(static_cast<std::size_t>(v) * s.width + u) * 4 + k] = {xn, yn};
                }
    }

    cv::Mat render(const cv::Matx33d& r, const cv::Vec3d& t) const {
        const cv::Size s = cam_.image_size;
        cv::Mat out(s, CV_8UC1);
        const cv::Vec3d n(r(0, 2), r(1, 2), r(2, 2));
        const cv::Matx33d rt = r.t();
        // Board coordinates centred: inner corner (c, r) at ((c - 4) * sq, (r - 2.5) * sq) + offset.
        const double sq = 30, ox = 4 * sq, oy = 2.5 * sq;
        for (int v = 0; v < s.height; ++v)
            for (int u = 0; u < s.width; ++u) {
                int sum = 0;
                for (int k = 0; k < 4; ++k) {
                    const cv::Point2d& xn = rays_[(static_cast<std::size_t>(v) * s.width + u) * 4 + k];
                    const cv::Vec3d d(xn.x, xn.y, 1);
                    const double lambda = n.dot(t) / n.dot(d);
                    const cv::Vec3d b = rt * (lambda * d - t);
                    const double x = b[0] + ox, y = b[1] + oy;  // from the first inner corner
                    int value = 90;                             // background
                    if (x >= -2 * sq && x < 10 * sq && y >= -2 * sq && y < 7 * sq)
                        value = 225;  // white margin
                    if (x >= -sq && x < 9 * sq && y >= -sq && y < 6 * sq)
                        value =
                            ((static_cast<int>(std::floor(x / sq)) + static_cast<int>(std::floor(y / sq))) &
                             1)
                                ? 30
                                : 225;
                    sum += value;
                }
                out.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>((sum + 2) / 4);
            }
        return out;
    }

  private:
    facecap::board::Calibration cam_;
    std::vector<cv::Point2d> rays_;
};

// Twelve views: the board across the image (its corners too, where the distortion is) and tilted.
inline std::vector<std::pair<std::string, cv::Mat>> rendered_views(const facecap::board::Calibration& cam) {
    const ChessboardRenderer r(cam);
    std::vector<std::pair<std::string, cv::Mat>> frames;
    const double pos[6][2] = {{-130, -80}, {0, -85}, {130, -80}, {-130, 80}, {0, 85}, {130, 80}};
    for (int i = 0; i < 12; ++i) {
        const double tilt = i < 6 ? 1 : -1;
        const cv::Matx33d rot =
            chessboard_rotation(tilt * (18 + 4 * (i % 3)), -tilt * (14 + 5 * (i % 2)), 6.0 * (i % 4) - 9);
        const cv::Vec3d t(pos[i % 6][0], pos[i % 6][1], 560 + 25 * (i % 3));
        char name[16];
        std::snprintf(name, sizeof name, "view_%02d", i);
        frames.emplace_back(name, r.render(rot, t));
    }
    return frames;
}

}  // namespace facecap::test
