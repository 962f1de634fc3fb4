// The per-frame Active Appearance Algorithm (thesis 3.7) with view switching (4.3) and loss recovery (3.11).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/face_model.hpp"

namespace facecap::tracker {

enum class TrackState : std::uint8_t { Tracking = 0, Lost = 1, Recovering = 2 };
const char* to_string(TrackState s);

enum class TrackerKind { Float, Fixed };
const char* to_string(TrackerKind k);

// How track() picks the view of a frame (docs/tracker.md, "Views").
enum class ViewPolicy {
    // Stay in the current view while the yaw is inside its range; switch when a fit leaves it.
    Hysteresis,
    // As Hysteresis where the previous yaw is inside one view's range only; inside the overlap of two views
    // fit both, and the outer view takes the frame if its own fitted yaw is beyond the overlap's middle.
    Overlap,
};
const char* to_string(ViewPolicy p);

struct TrackerConfig {
    int max_iterations = 20;  // thesis 3.7
    int max_halvings = 3;     // k = 1, 2, 3
    // Stopping rule (docs/tracker.md): also stop after an accepted step that lowered the error e by less
    // than this fraction of e (0: only when every halving fails or after max_iterations, as in the thesis).
    double min_improvement = 0.002;
    // Loss: the relative residual ||r||^2 above lost_factor x the view's training residual (mean of the
    // training images at their fitted parameters), or the face leaving the frame.
    double lost_factor = 30.0;
    double max_out_of_frame = 0.25;  // fraction of samples outside the frame that counts as lost
    bool recover = true;
    int recovery_starts = 9;  // multi-start search size when lost
    // Pinhole tracking (docs/tracker.md): with a camera the tracker projects with perspective in the same
    // parameters, scale = fx * head_mm_per_unit / Z and (tx, ty) = the image of the head origin
    // (project_pinhole_params); pinhole_head_pose() gives the head in camera millimetres.
    std::optional<PinholeCamera> camera;
    double head_mm_per_unit = 90;  // the model's size: millimetres per CANDIDE unit (only for the 3D pose)
    ViewPolicy view_policy = ViewPolicy::Overlap;  // measured better on the synthetic yaw sweep (docs/accuracy.md)
    // > 0: every AU is kept in [-au_limit, au_limit] during the fit (a prior for faces the appearance model
    // explains badly, docs/accuracy.md "Synthetic sequences"); 0 = no limit (the thesis).
    double au_limit = 0;
};

struct TrackResult {
    FaceParams params;
    TrackState state = TrackState::Tracking;
    int view = 0;           // index into the bundle's views
    double residual = 0;    // e = c_x ||r||^2 of the accepted parameters (4.4)
    double relative = 0;    // ||r||^2 / the view's training residual: the quality score (1 = as in training)
    int iterations = 0;     // accepted AAA iterations
    int evaluations = 0;    // warps done (including rejected steps and recovery)
    int out_of_frame = 0;   // samples clamped at the frame border
};

class Tracker {
public:
    virtual ~Tracker() = default;
    // Starts (or restarts) from known parameters, e.g. a GSA or a landmark fit of the first frame.
    void reset(const FaceParams& p);
    // Tracks one CV_8UC1 frame from the previous result into `out`. With `out` reused from frame to frame
    // nothing is allocated after the first frames (a lost frame's recovery search may allocate).
    void track(const cv::Mat& frame, TrackResult& out);
    TrackResult track(const cv::Mat& frame);  // the same, returning a new result
    // Finds the face without any prior: a multi-start search over positions and scales around the training
    // mean pose; returns the best fit (check its `relative` quality). Does not change the tracker's state.
    TrackResult acquire(const cv::Mat& frame);
    // One AAA run from `start` on `frame` with a given view (no view switching, no recovery), into `out`
    // (`start` may be out.params). Allocation-free when `out` already holds parameters of this size.
    void fit(const cv::Mat& frame, const FaceParams& start, int view, TrackResult& out);
    TrackResult fit(const cv::Mat& frame, const FaceParams& start, int view);
    // Residual energy e = c_x ||r||^2 of the parameters, and the update dp = U r it gives.
    double evaluate(const cv::Mat& frame, int view, const Eigen::VectorXd& p, Eigen::VectorXd& dp, int* out_of_frame = nullptr);
    // The same in two halves: the energy alone, then (only if wanted) the update dp = U r of the residual
    // that error() just formed. The AAA loop asks for dp only at accepted steps: a rejected step's update is
    // never used. update() after anything but error() of the same tracker is undefined.
    double error(const cv::Mat& frame, int view, const Eigen::VectorXd& p, int* out_of_frame = nullptr);
    void update(Eigen::VectorXd& dp);

    const ModelBundle& bundle() const { return bundle_; }
    const TrackerConfig& config() const { return config_; }
    const FaceParams& current() const { return current_; }
    int view() const { return view_; }
    // The view for a yaw, with hysteresis: stay in `current` while the yaw is inside its range.
    int choose_view(double yaw, int current) const;
    const Eigen::Matrix2Xd& project(const Eigen::VectorXd& p);  // image vertices at p (the implementation's projection)

protected:
    Tracker(const ModelBundle& bundle, TrackerConfig config);
    // e at p (+inf when there is no texture to compare); keeps what update_impl needs (its residual).
    virtual double error_impl(const cv::Mat& frame, int view, const Eigen::VectorXd& p, int& out_of_frame) = 0;
    // dp = U r of `view` for the last error_impl, which was finite (dp has the parameter count).
    virtual void update_impl(int view, Eigen::VectorXd& dp) = 0;
    virtual void project_impl(const Eigen::VectorXd& p, Eigen::Matrix2Xd& out) = 0;

    const ModelBundle& bundle_;
    TrackerConfig config_;
    ShapedModel shaped_;
    std::vector<double> train_residual_;  // per view: ||r||^2 of the training images (mean)
    Eigen::Matrix2Xd vertices_;

private:
    TrackResult recover(const cv::Mat& frame);
    // The view choice and fit of one frame from `start` (view_policy.cpp); `view` in: the current view, out:
    // the view of the result.
    void fit_views(const cv::Mat& frame, const FaceParams& start, int& view, TrackResult& res);
    // Another view whose range also holds `yaw` (the nearest to `view`), or -1.
    int overlap_neighbour(double yaw, int view) const;
    TrackResult view_alt_;  // the second view's fit in an overlap (ViewPolicy::Overlap)
    Eigen::VectorXd fit_p_, fit_dp_, fit_cand_;  // fit()'s work vectors, kept between calls
    int update_view_ = -1;   // the last error()'s view, -1 when it had no texture (dp = 0)
    int update_params_ = 0;  // its parameter count
    FaceParams current_;
    FaceParams last_good_;
    int view_ = 0;
    bool lost_ = false;
};

// Both implementations keep a reference to the bundle: it must outlive the tracker.
std::unique_ptr<Tracker> make_tracker(const ModelBundle& bundle, TrackerKind kind, TrackerConfig config = {});

// Deterministic projection used by the fixed-point path: scalar loops, table-free trigonometry from basic
// IEEE operations only. Weak perspective, or project_deterministic_pinhole if `shaped` has a camera.
void project_deterministic(const ShapedModel& shaped, const Eigen::VectorXd& p, Eigen::Matrix2Xd& out);

}  // namespace facecap::tracker
