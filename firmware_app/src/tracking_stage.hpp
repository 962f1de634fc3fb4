// The face-specific part of facecapd: the tracker with its take initialisation, live smoothing and packet
// fields (TrackingStage), and the error measure against ground-truth landmarks (LandmarkErrorMeasure).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/downstream/packet.hpp"
#include "facecap/session/types.hpp"
#include "facecap/tracker/init_spec.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/smoothing.hpp"
#include "facecap/tracker/tracker.hpp"

namespace facecap::daemon {

// What the tracking thread does with a frame. The daemon's is TrackingStage; pipeline tests plug in doubles.
class FrameProcessor {
  public:
    virtual ~FrameProcessor() = default;
    virtual std::vector<std::string> au_names() const = 0;
    // A take starts: the next frame initialises the tracker.
    virtual void begin_take() = 0;
    // Tracks one CV_8UC1 frame. Fills row.state/view/pose/au/residual/iterations, `params` with the raw
    // parameter vector [rx, ry, rz, scale, tx, ty, alpha...], and the packet's state and parameter fields.
    virtual void track(const cv::Mat& luma, session::FrameRow& row, std::vector<double>& params,
                       downstream::ParamPacket& packet) = 0;
    // A frame captured but not tracked: the packet repeats the last values sent, state dropped.
    virtual void fill_dropped(downstream::ParamPacket& packet) = 0;
    // What happened at the last initialisation ("" if none yet), for the session's events.
    virtual std::string init_note() const { return {}; }
    // The model in use since the last begin_take() (manifest `model`, `model_info`); "" / empty: unknown.
    virtual std::string model_path() const { return {}; }
    virtual std::vector<std::pair<std::string, std::string>> model_info() const { return {}; }
};

// Records per-frame error against ground truth; called on the recording thread.
class ErrorMeasure {
  public:
    virtual ~ErrorMeasure() = default;
    virtual void begin_take() = 0;
    // `params` empty: no fit (a dropped frame).
    virtual void add(const std::string& stem, const std::vector<double>& params) = 0;
    // summary.json keys (error_mean, error_max, ...); empty when no frame had ground truth.
    virtual std::vector<std::pair<std::string, double>> summary() const = 0;
};

struct TrackingOptions {
    tracker::TrackerKind kind = tracker::TrackerKind::Fixed;
    tracker::TrackerConfig config;
    // Auto: multi-start search on the take's first frame (the grid of `facecap track --init auto`);
    // Mean: the bundle's mean parameters; Gsa: parameters from a GSA file. Never Landmarks on the unit.
    tracker::InitSpec init;
    bool smoothing = true;                // causal moving average on the parameters sent (not recorded)
    std::optional<double> lost_residual;  // a frame with a larger residual is reported lost
};

// The settings a take is tracked with as the manifest's `tracker` map (every TrackingOptions and TrackerConfig
// field; numbers in shortest round-trip text) and back, so `facecap replay` tracks with exactly these.
using ManifestValues = std::vector<std::pair<std::string, std::string>>;
ManifestValues tracking_manifest(const TrackingOptions& options);
// Throws std::invalid_argument naming the key when one is missing or malformed.
TrackingOptions tracking_from_manifest(const ManifestValues& values);

class TrackingStage final : public FrameProcessor {
  public:
    // The bundle must outlive the stage. Throws tracker::InputError for a GSA start that does not read, and
    // std::invalid_argument for a Landmarks start.
    TrackingStage(const tracker::ModelBundle& bundle, TrackingOptions options);

    std::vector<std::string> au_names() const override;
    void begin_take() override;
    void track(const cv::Mat& luma, session::FrameRow& row, std::vector<double>& params,
               downstream::ParamPacket& packet) override;
    void fill_dropped(downstream::ParamPacket& packet) override;
    std::string init_note() const override { return init_note_; }

    // Lag of the live output in frames for each parameter (0 without smoothing).
    std::vector<double> output_lag_frames() const;

  private:
    tracker::FaceParams initial_params(const cv::Mat& first);
    void fill_packet(downstream::ParamPacket& packet, const Eigen::VectorXd& p, FrameState state, int view,
                     double residual, int iterations) const;

    const tracker::ModelBundle& bundle_;
    TrackingOptions options_;
    std::unique_ptr<tracker::Tracker> tracker_;
    tracker::TrackResult result_;  // the last frame's, reused (Tracker::track without allocation)
    tracker::LiveSmoother smoother_;
    std::optional<tracker::FaceParams> gsa_init_;
    bool need_init_ = true;
    std::string init_note_;
    // The last values sent for a good frame (repeated for lost and dropped frames).
    Eigen::VectorXd last_sent_;
    int last_view_ = 0;
};

// Reads the initial parameters of a GSA file for `bundle` (throws tracker::InputError naming the file).
tracker::FaceParams read_gsa_params(const tracker::ModelBundle& bundle, const std::filesystem::path& file);

// Ground truth of frame S is <points_dir>/S.pts (fgnet68); frames without one are not scored.
class LandmarkErrorMeasure final : public ErrorMeasure {
  public:
    LandmarkErrorMeasure(const tracker::ModelBundle& bundle, std::filesystem::path points_dir);
    void begin_take() override { scores_.clear(); }
    void add(const std::string& stem, const std::vector<double>& params) override;
    std::vector<std::pair<std::string, double>> summary() const override;

  private:
    tracker::ShapedModel shaped_;
    std::filesystem::path points_dir_;
    std::vector<tracker::FrameScore> scores_;
};

}  // namespace facecap::daemon
