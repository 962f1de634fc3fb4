// Choosing varied, sharp training frames from a training take (issue 10, `facecap pick`).
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace facecap::tracker {

// Sharpness: the variance of the Laplacian (3x3) of the CV_8UC1 frame inside `roi` (clipped to the frame;
// an empty roi = the whole frame). A blurred copy of a frame scores far lower than the frame.
double sharpness(const cv::Mat& frame, const cv::Rect& roi = {});

// An appearance descriptor for frames without a model: the frame area-averaged to 16 x 12, centred and
// scaled to unit norm (so the same view under another exposure gives about the same descriptor).
Eigen::VectorXd appearance_descriptor(const cv::Mat& frame);

struct PickOptions {
    int count = 30;
    // A frame is blurred when its sharpness is below this fraction of the median sharpness of the take.
    double min_sharpness_ratio = 0.5;
};

struct PickResult {
    std::vector<int> picked;    // indices into the input, in the order chosen
    std::vector<bool> blurred;  // per input frame
    double median_sharpness = 0;
};

// Rejects blurred frames, z-scores each descriptor dimension over the sharp frames, then farthest-point
// sampling: the first pick is the sharp frame nearest the mean descriptor, each next pick the sharp frame
// farthest from every pick so far. Picks fewer than `count` only when fewer frames are sharp. Throws
// std::invalid_argument when the sizes differ or a descriptor's length differs from the first.
PickResult pick_frames(const std::vector<Eigen::VectorXd>& descriptors, const std::vector<double>& sharpness,
                       const PickOptions& options);

}  // namespace facecap::tracker
