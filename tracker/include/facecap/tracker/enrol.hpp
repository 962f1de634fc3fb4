// Enrolling a new actor without landmark files (issue 10): the automatic first fit of a frame with a generic
// multi-person bundle, and the bootstrapping that refines the first fits with models of the actor's own
// frames.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/tracker.hpp"

namespace facecap::tracker {

// The multi-start search of the first fit: Tracker::acquire (the bundle's mean pose on a grid around the
// frame centre), plus a wider grid of scales (relative to the bundle's mean scale) and positions (fractions
// of the frame size around its centre). The best start by relative residual is then refined by AAA runs
// from small pose perturbations of it, kept when they lower the residual.
struct FirstFitOptions {
    std::vector<double> scales{0.6, 0.75, 0.9, 1.1, 1.35, 1.65};
    std::vector<double> dx{-0.3, -0.15, 0.0, 0.15, 0.3};
    std::vector<double> dy{-0.2, -0.1, 0.0, 0.1, 0.2};
    int refine_rounds = 2;
    // A fit whose relative residual (1 = as on the bundle's training images) is above this, or with more
    // than max_out_of_frame of its samples outside the frame, is "not fitted".
    double max_relative = 60.0;
    double max_out_of_frame = 0.1;
    TrackerKind kind = TrackerKind::Float;
};

struct FrameFit {
    bool fitted = false;
    FaceParams params;     // pose and the bundle's selected AUs
    double residual = 0;   // e = c_x ||r||^2 under the bundle that fitted it
    double relative = 0;   // residual / the view's training residual
    int out_of_frame = 0;  // samples clamped at the frame border
    int view = 0;
    std::string reason;  // why the frame was not fitted (empty when fitted)
};

// Fits one CV_8UC1 frame with `bundle` (normally the generic IMM bundle) without any landmark file.
// Never throws for a frame that holds no face: returns fitted = false with the reason.
FrameFit first_fit(const ModelBundle& bundle, const cv::Mat& frame, const FirstFitOptions& options = {});

// The GSA of a fit (every shape and animation unit of the bundle's model; sigma = the bundle's shape).
Gsa fit_to_gsa(const ModelBundle& bundle, const FaceParams& params);
// Image vertices (2 x N) of a fit under a bundle (its person base shape, weak perspective).
Eigen::Matrix2Xd fit_vertices(const ModelBundle& bundle, const FaceParams& params);

struct EnrolFrame {
    std::string name;  // stem
    cv::Mat frame;     // CV_8UC1
};

struct EnrolRound {
    int fitted = 0;            // frames with a fit after the round
    double mean_relative = 0;  // mean relative residual of the round's fits (held-out models from round 1 on)
    double mean_shift_px = 0;  // mean vertex displacement from the previous round, pixels
};

struct EnrolOptions {
    FirstFitOptions first;
    // Bootstrapping: train an actor bundle from the current fits, re-fit every frame with a model that
    // did not see it (k-fold), repeat. Round 0 is the generic first fit.
    int rounds = 3;
    int folds = 5;
    BundleOptions bundle;  // of the actor bundles (views, modes/variance, name, created)
    std::function<void(const std::string&)> progress;
};

struct EnrolResult {
    std::vector<FrameFit> fits;      // per input frame, of the best round (fits[i].fitted false: reported)
    std::vector<EnrolRound> rounds;  // round 0 = the generic first fit
    int best_round = 0;              // the round kept: lowest mean relative residual among rounds >= 1
                                     // (round 0 when no bootstrapping round ran)
    PersonShape shape;               // the shape used for the actor (the generic bundle's mean shape)
};

// Enrols an actor from `frames` with the generic bundle. Throws std::invalid_argument if fewer than
// 3 frames can be fitted (no actor model can be trained from fewer).
EnrolResult enrol(const ModelBundle& generic, const std::vector<EnrolFrame>& frames,
                  const EnrolOptions& options);

// Trains an actor bundle from fitted frames (those with fitted = true) with the given shape.
ModelBundle train_actor(const ModelBundle& generic, const std::vector<EnrolFrame>& frames,
                        const std::vector<FrameFit>& fits, const PersonShape& shape,
                        const BundleOptions& options);

}  // namespace facecap::tracker
