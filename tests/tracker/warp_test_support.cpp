// Helpers for the warp tests and the warp digest.
#include "warp_test_support.hpp"

#include <cmath>
#include <numbers>

namespace facecap::warptest {

cv::Mat smooth_texture(int width, int height, std::uint64_t seed, double min_period) {
    Lcg rng(seed);
    struct Wave {
        double kx, ky, phase, amp;
    };
    Wave waves[4];
    for (auto& w : waves) {
        const double period = rng.uniform(min_period, 3 * min_period);
        const double angle = rng.uniform(0, std::numbers::pi);
        w.kx = 2 * std::numbers::pi / period * std::cos(angle);
        w.ky = 2 * std::numbers::pi / period * std::sin(angle);
        w.phase = rng.uniform(0, 2 * std::numbers::pi);
        w.amp = rng.uniform(10, 24);
    }
    cv::Mat t(height, width, CV_8UC1);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            double v = 128;
            for (const auto& w : waves) v += w.amp * std::cos(w.kx * x + w.ky * y + w.phase);
            t.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::lround(v));
        }
    return t;
}

cv::Mat noise_image(int width, int height, std::uint64_t seed) {
    Lcg rng(seed);
    cv::Mat m(height, width, CV_8UC1);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(rng.next() >> 24);
    return m;
}

facecap::tracker::Pose pose_from_eye_corners(const facecap::tracker::CandideModel& model,
                                             const Eigen::Vector2d& right_outer,
                                             const Eigen::Vector2d& left_outer) {
    // Model: left outer corner 20 (+x), right outer corner 53; image: subject's left on the right.
    const Eigen::Vector3d ml = model.vertices.at(20), mr = model.vertices.at(53);
    const Eigen::Vector2d d_img = left_outer - right_outer;
    const Eigen::Vector2d d_mod(ml.x() - mr.x(), -(ml.y() - mr.y()));  // M flips y
    facecap::tracker::Pose p;
    p.scale = d_img.norm() / d_mod.norm();
    p.rz = std::atan2(d_mod.y(), d_mod.x()) - std::atan2(d_img.y(), d_img.x());
    p.rz *= 180.0 / std::numbers::pi;  // +rz turns counter-clockwise in the image (y down)
    // Translation: the eye midpoint projects onto the landmarks' midpoint.
    p.tx = p.ty = 0;
    const Eigen::Matrix3Xd mid = ((ml + mr) / 2).eval();
    const Eigen::Matrix2Xd at0 = facecap::tracker::project_weak(mid, p);
    const Eigen::Vector2d target = (left_outer + right_outer) / 2;
    p.tx = target.x() - at0(0, 0);
    p.ty = target.y() - at0(1, 0);
    return p;
}

}  // namespace facecap::warptest
