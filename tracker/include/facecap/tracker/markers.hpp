// Skin-texture virtual markers (thesis chapter 2): frame-to-frame patch tracking with NCC, mutual
// information, N4 high-pass + L1, or a normalised derivative-profile model; plus the marker error measure.
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/landmarks.hpp"

namespace facecap::tracker {

// How a candidate position is scored against the marker's reference.
//  Ncc        normalised cross-correlation of the patch (thesis 2.2), maximised.
//  MutualInfo mutual information of the patch grey levels (2.3.1), maximised. Each patch is binned by its own
//             grey-level ranks into `mi_bins` equal-population bins, so the score is unchanged by any
//             strictly increasing grey-level remap.
//  N4L1       L1 distance of the N4 high-pass (4 X5 - X2 - X4 - X6 - X8, 2.3.2) of the patches, minimised.
//  Profile    Mahalanobis distance of normalised derivative profiles (2.4.1) through the candidate, one
//             horizontal and one vertical, to a mean/covariance learned over the first frames; minimised.
enum class MarkerCriterion { Ncc, MutualInfo, N4L1, Profile };

const char* criterion_name(MarkerCriterion c);                          // "ncc", "mi", "n4l1", "profile"
std::optional<MarkerCriterion> parse_criterion(std::string_view name);  // the names above

// Where the reference patch of Ncc/MutualInfo/N4L1 comes from.
//  Fixed       the patch of the init frame, kept for the whole sequence (no drift by construction, but no
//              adaptation to expression/pose change).
//  EveryFrame  the patch at the tracked position in the previous frame (the thesis' frame k -> k+1 matching;
//              adapts, but every step's error accumulates).
enum class TemplateUpdate { Fixed, EveryFrame };

struct MarkerOptions {
    MarkerCriterion criterion = MarkerCriterion::Ncc;
    int patch_size = 15;   // odd; the patch compared (thesis: 15 x 15)
    int search_size = 25;  // odd, > patch_size; the area that holds every candidate patch (thesis: 25 x 25),
                           // so the displacement searched is +-(search_size - patch_size) / 2 per axis
    TemplateUpdate update =
        TemplateUpdate::Fixed;  // chosen from the Talking Face measurement (docs/markers.md)
    bool subpixel =
        true;         // paraboloid fit to the 3 x 3 scores around the best (per-axis parabolas as fallback)
    int mi_bins = 8;  // MutualInfo: equal-population bins per patch (8 x 8 joint cells for 225 pixels)
    int profile_length = 15;  // Profile: pixels per profile (n), odd; n - 1 derivatives each
    int profile_learn_frames =
        25;  // Profile: frames (init included) whose tracked profiles form the model, then frozen
    double profile_shrinkage = 0.5;  // Profile: covariance = (1-s) sample + s (trace/d) I, s in (0, 1]
};

struct MarkerStatus {
    Eigen::Vector2d position{0, 0};      // image pixels, (0,0) = centre of the top-left pixel
    Eigen::Vector2d displacement{0, 0};  // this frame's motion
    double score = 0;       // the criterion's value at the chosen (integer) position: r, nats, L1 or d^2
    double confidence = 0;  // 0..1: Ncc max(r,0); MI I/min(H_A,H_B); N4L1 1 - L1/(sum|p|+sum|q|);
                            // Profile exp(-d^2 / (2 dim))
    bool lost = false;      // the search area left the image (or the patch was outside at init); a lost
                            // marker keeps its last position and is not searched again
};

// Tracks a set of virtual markers from frame to frame. One instance per sequence; no threads, no I/O.
class MarkerTracker {
  public:
    // Throws std::invalid_argument for inconsistent options (even sizes, search <= patch, bins < 2, ...).
    explicit MarkerTracker(MarkerOptions options);
    ~MarkerTracker();
    MarkerTracker(MarkerTracker&&) noexcept;
    MarkerTracker& operator=(MarkerTracker&&) noexcept;

    // Starts the markers at `points` on `frame` (CV_8UC1). Markers too close to the border are lost at once.
    // Throws std::invalid_argument for an empty or non-CV_8UC1 frame.
    void init(const cv::Mat& frame, const std::vector<Eigen::Vector2d>& points);
    // Finds every marker in the next frame (same size as the init frame, else std::invalid_argument).
    std::vector<MarkerStatus> track(const cv::Mat& frame);

    const std::vector<Eigen::Vector2d>& points() const { return points_; }
    const std::vector<MarkerStatus>& status() const { return status_; }
    const MarkerOptions& options() const { return options_; }
    int frames_tracked() const { return frames_; }

    // The border margin a marker needs: its search area (plus filter/profile support) must fit in the image.
    int margin() const;

  private:
    struct Marker;
    MarkerOptions options_;
    std::vector<Eigen::Vector2d> points_;
    std::vector<MarkerStatus> status_;
    std::vector<Marker> markers_;
    cv::Size size_;
    int frames_ = 0;
};

// ---- building blocks, exposed for tests and tools ------------------------------------------------------

// r of thesis 2.2 for two equal-size CV_32F patches; 0 when either is flat.
double ncc(const cv::Mat& a, const cv::Mat& b);
// Mutual information (nats) of two equal-size CV_32F patches, each binned by its own ranks into `bins` bins.
double mutual_information(const cv::Mat& a, const cv::Mat& b, int bins);
// N4 high-pass of a CV_32F image: (rows-2) x (cols-2), the 1-pixel rim dropped.
cv::Mat n4_filter(const cv::Mat& img);
// Normalised derivative profile (2.4.1) of grey levels g_0..g_{n-1}: dg / (sum|dg| + n - 1). The n - 1 in the
// denominator (one grey level per step) keeps flat profiles from amplifying noise; it costs exact scale
// invariance only for profiles with less than ~1 grey level of contrast per step.
Eigen::VectorXd normalized_derivative_profile(const Eigen::VectorXd& grey);
// Thesis 2.4.2: along the line p + t u, t = -half..half (u normalised, bilinear sampling), the sub-pixel t of
// the strongest edge, i.e. the largest |g(t+1/2) - g(t-1/2)|, refined by a parabola. nullopt if the line
// leaves the image or is flat.
std::optional<double> strongest_edge(const cv::Mat& frame, const Eigen::Vector2d& p, const Eigen::Vector2d& u,
                                     int half);

// ---- error measure -------------------------------------------------------------------------------------

// Marker error in one frame: mean distance between tracked[i] and truth.points[indices[i]], divided by the
// ground-truth outer-eye-corner distance (fgnet68 27 and 32, as error_measure.hpp). Lost markers count at
// their last position.
struct MarkerFrameError {
    double error = 0;      // mean normalised distance
    double max_error = 0;  // worst point, normalised
    double interocular_px = 0;
    std::vector<double> point_error;  // normalised, one per index
};
// Throws std::invalid_argument if an index is out of range, the sizes differ or the eye corners coincide.
MarkerFrameError marker_error(const std::vector<Eigen::Vector2d>& tracked, const Landmarks& truth,
                              const std::vector<int>& indices);

// Point subsets by name: "all" (0..67), "scored" (the 15 points of error_measure.hpp), "eye-corners"
// (fgnet68 27, 29, 32, 34), or a comma list of indices. Throws std::invalid_argument naming the problem.
std::vector<int> parse_point_subset(std::string_view spec, Markup markup);

}  // namespace facecap::tracker
