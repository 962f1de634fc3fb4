// Training a view's texture model and update matrix (thesis 3.6, 3.8, 4.3) from fitted training images.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "facecap/tracker/texture_model.hpp"

namespace facecap::tracker {

// Perturbation steps of thesis 3.8 (K steps of h each side): rotation h = 0.01 rad; scale and translation
// relative to the image's scale (h = 0.5 % and 1 % of it); AUs h = 0.01.
struct StepSizes {
    double rotation_deg = 0.01 * 57.29577951308232;
    double scale_rel = 0.005;
    double translation_rel = 0.01;
    double au = 0.01;
    int steps = 20;  // K
    // The step of parameter j at parameter vector p (pose-relative steps use p's scale).
    double step(int j, const Eigen::VectorXd& p) const;
};

// A fitted training image: its grey frame, the person's base shape and the fitted parameters.
struct TrainingSample {
    std::string name;
    cv::Mat frame;           // CV_8UC1
    Eigen::Matrix3Xd base;   // person base shape (3 x N): g-bar + S sigma + asymmetric terms
    FaceParams params;       // pose and the selected AUs
};

// The yaw ranges of thesis 4.3 as facecap uses them (hysteresis happens inside the overlaps).
struct ViewSpec {
    double yaw = 0;                  // the view model's yaw
    double yaw_min = -25, yaw_max = 25;  // training images in this range train the view
    static ViewSpec for_yaw(double yaw);  // 0: |yaw| <= 25; +-45: 15..67.5 on that side; +-90: 60..125
};

struct ViewModel {
    ViewSpec spec;
    NormalizedFaceOptions face_options;
    NormalizedFace face;
    BaryLut lut;
    TextureModel texture;
    Eigen::MatrixXf gradient;  // G, pixels x parameters
    Eigen::MatrixXf update;    // U = -pinv(G), parameters x pixels
    double cx = 1;             // error coefficient (4.4): 1 / pixel count unless measured otherwise
    double condition = 0;      // of G (largest / smallest singular value)
    int images = 0;            // training images used
    double train_residual = 0;  // mean ||r||^2 of the training images at their fitted parameters
};

struct TrainOptions {
    AuSelection aus;
    int modes = 0;           // > 0: keep this many eigenfaces
    double variance = 0.9;   // else keep this fraction of the variance
    StepSizes steps;
    std::function<void(const std::string&)> progress;  // called with a line now and then
};

// Warps `frame` at `vertices` (2 x N) into the view's normalised face (float bilinear) and normalises it.
Eigen::VectorXf sample_texture(const cv::Mat& frame, const Eigen::Matrix2Xd& vertices, const BaryLut& lut);

// Trains one view from the samples whose yaw lies in its range. Throws std::runtime_error if fewer than
// two samples fall in the range.
ViewModel train_view(const CandideModel& model, const std::vector<TrainingSample>& samples, const ViewSpec& spec,
                     const NormalizedFaceOptions& face_options, const TrainOptions& options);

// Residual energy ||r||^2 of a sample at parameters p under a view (the quantity the tracker minimises).
double residual_energy(const ViewModel& view, const cv::Mat& frame, const ShapedModel& shaped, const FaceParams& p);

}  // namespace facecap::tracker
