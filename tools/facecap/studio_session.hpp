// `facecap studio`: the state behind the browser tool (frames, fits, the technician's points, saving,
// training), independent of HTTP. Every method takes and returns JSON; a bad request throws StudioError.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/tracker.hpp"
#include "person_file.hpp"
#include "sequence.hpp"
#include "studio_take.hpp"

namespace facecap::tools::studio {

using nlohmann::json;
using fs_path = std::filesystem::path;

// A request the studio refuses: HTTP status and a message for the page.
class StudioError : public std::runtime_error {
  public:
    StudioError(int status, const std::string& message) : std::runtime_error(message), status_(status) {}
    int status() const { return status_; }

  private:
    int status_;
};

struct StudioOptions {
    std::string sequence, out, model, frames, list, wfm;
    // Reviewing a take (docs/studio.md "Reviewing a tracked take"): the sequence of the training fits already
    // in `out`, which Train uses with the take frames added to the training set.
    std::string training;
    std::string self_exe;  // the facecap binary, run as a child process for `facecap train`
};

// One point the technician can drag: a landmark <-> model correspondence of adapt.hpp (the points of
// points.yaml with a CANDIDE-3 vertex, plus the eyelid mid-points), in the FGNet 68-point layout.
struct StudioPoint {
    std::string name;
    int landmark;               // index in the 68-point .pts
    std::vector<int> vertices;  // the model point is their mean
    bool scored;                // one of the error measure's points
};

// The FGNet 68-point layout as the studio writes it: the CANDIDE-3 vertex whose fitted position fills
// each index that is not a correspondence (see docs/studio.md).
const std::vector<int>& fgnet68_fill_vertices();

class Studio {
  public:
    // Training frames of `options.sequence`, or with `take` the frames of a tracked take (its bundle is the
    // model; a frame starts from its tracked parameters).
    explicit Studio(const StudioOptions& options, std::optional<Take> take = std::nullopt);
    ~Studio();
    Studio(const Studio&) = delete;
    Studio& operator=(const Studio&) = delete;

    json session();                                   // frames, model topology, AUs, points
    json frame(int index);                            // the frame's state (fits it on first use)
    std::vector<std::uint8_t> frame_jpeg(int index);  // grey JPEG of the frame; throws StudioError
    json fit(int index, const json& body);            // {targets:[{x,y,pinned}...]}: refit to the points
    json set_params(int index, const json& body);     // {params:{rx,ry,rz,scale,tx,ty,alpha:[...]}}
    json set_status(int index, const json& body);     // {status:"accepted"|"rejected"|"none"}
    json reset(int index);                            // back to the initial fit, no pinned points
    json save();                                      // writes the accepted frames
    json start_train(const json& body);               // {name:"actor"}: saves, runs `facecap train`
    json train_status();
    // Reviewing a take: its timeline (state, view, residual per frame, the worst first) and "add to the
    // training set" (accept + save, the frame's image into the fit folder); StudioError 400 without a take.
    json take();
    json add(int index);

  private:
    struct Frame {
        bool prepared = false;
        std::string error;  // the frame could not be read
        cv::Mat image;
        tracker::FaceParams params, initial;
        std::vector<Eigen::Vector2d> targets;  // one per StudioPoint
        std::vector<bool> pinned;
        std::string source;   // gsa | first_fit | acquire | mean
        std::string message;  // shown in the page (e.g. why the automatic fit failed)
        std::string status = "none";
    };
    struct TrainJob {
        std::string state = "idle";  // idle | running | done | failed
        std::string name, model_path, log_path, message;
        std::vector<std::string> stems;  // every frame trained on (a take's training frames included)
        json residuals = json::array();
        json views = json::array();  // the trained bundle's views: yaw, images
        double seconds = 0;
    };

    Frame& checked(int index);
    void prepare(int index);
    void initial_fit(Frame& f);
    bool tracked_fit(Frame& f, int index) const;  // a take frame's tracked parameters, if it has them
    json frame_json(int index) const;
    Eigen::Matrix2Xd vertices(const Frame& f, const std::string& stem) const;
    std::vector<Eigen::Vector2d> model_points(const Eigen::Matrix2Xd& v) const;
    double energy(const Frame& f, const std::vector<Eigen::Vector2d>& mp) const;
    const tracker::PersonShape& shape_of(const std::string& stem) const;
    tracker::Landmarks landmarks(const Frame& f, const Eigen::Matrix2Xd& v) const;
    json save_locked();
    void save_frame(const fs_path& out, std::size_t i, std::vector<std::string>& stems,
                    std::vector<Eigen::Matrix2Xd>& verts);
    void save_lists(const fs_path& out, const std::vector<std::string>& stems,
                    const std::vector<Eigen::Matrix2Xd>& verts);
    // Reviewing a take: the take frames this studio decides on (added once, or accepted/rejected here), and
    // the other stems of the fit folder's training set (accepted.txt, else its fits), which stay in it.
    std::set<std::string> take_stems_managed() const;
    std::vector<std::string> kept_training_stems() const;
    fs_path take_image(const std::string& stem) const;  // FITDIR/take/<stem>.pgm: an added take frame's image
    json take_json() const;
    json take_frame_json(std::size_t i) const;
    std::vector<std::string> train_args(const std::string& name, const std::string& model_path) const;
    void train_worker(std::vector<std::string> args, std::string log_path);

    StudioOptions opt_;
    tracker::CandideModel model_;
    std::shared_ptr<const tracker::ModelBundle> bundle_;
    tracker::AuSelection aus_;
    PersonFile persons_;
    tracker::PersonShape default_shape_;
    std::optional<Take> take_;
    Sequence seq_;
    std::vector<SequenceItem>
        items_;  // the studio's frames (all of a take's are in take_->frames, same order)
    std::vector<StudioPoint> points_;
    std::vector<Frame> frames_;
    std::mutex mutex_;
    TrainJob job_;
    std::thread train_thread_;
};

}  // namespace facecap::tools::studio
