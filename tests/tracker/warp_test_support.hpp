// Helpers for the warp tests and the warp digest: smooth textures, noise frames, a rough pose from landmarks.
#pragma once

#include <cstdint>
#include <filesystem>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"

namespace facecap::warptest {

// Deterministic 64-bit LCG (same sequence on every CPU and standard library).
class Lcg {
  public:
    explicit Lcg(std::uint64_t seed) : s_(seed * 6364136223846793005ull + 1442695040888963407ull) {}
    std::uint32_t next() {
        s_ = s_ * 6364136223846793005ull + 1442695040888963407ull;
        return static_cast<std::uint32_t>(s_ >> 32);
    }
    // Uniform integer in [lo, hi].
    std::int32_t range(std::int32_t lo, std::int32_t hi) {
        return lo + static_cast<std::int32_t>(next() % static_cast<std::uint32_t>(hi - lo + 1));
    }
    double uniform(double lo, double hi) { return lo + (hi - lo) * (next() / 4294967296.0); }

  private:
    std::uint64_t s_;
};

// Smooth texture (a few low-frequency cosines, periods >= min_period px), values within [30, 225].
cv::Mat smooth_texture(int width, int height, std::uint64_t seed, double min_period = 10.0);
// Uniform noise in [0, 255]: the worst case for interpolation error.
cv::Mat noise_image(int width, int height, std::uint64_t seed);

// Weak-perspective pose (rz, scale, tx, ty; rx = ry = 0) that puts CANDIDE-3's outer eye corners (vertices
// 20, 53) on the FGNet-68 outer eye corners (27 right, 32 left) of a Talking Face .pts file.
facecap::tracker::Pose pose_from_eye_corners(const facecap::tracker::CandideModel& model,
                                             const Eigen::Vector2d& right_outer,
                                             const Eigen::Vector2d& left_outer);

}  // namespace facecap::warptest
