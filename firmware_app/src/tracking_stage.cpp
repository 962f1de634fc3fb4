// TrackingStage and LandmarkErrorMeasure: the tracker, take initialisation, smoothing, error measure.
#include "tracking_stage.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

#include "facecap/tracker/error.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/landmarks.hpp"

namespace facecap::daemon {

namespace ft = facecap::tracker;

// The tracker's states are the first FrameStates, value for value.
static_assert(static_cast<int>(ft::TrackState::Tracking) == static_cast<int>(FrameState::Tracking));
static_assert(static_cast<int>(ft::TrackState::Lost) == static_cast<int>(FrameState::Lost));
static_assert(static_cast<int>(ft::TrackState::Recovering) == static_cast<int>(FrameState::Recovering));

tracker::FaceParams read_gsa_params(const tracker::ModelBundle& bundle, const std::filesystem::path& file) {
    return ft::face_params_from_gsa(bundle.model, bundle.selection, ft::read_gsa(file), file.string());
}

namespace {

std::string exact(double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

// The manifest's values by key, read with the type of the field they fill.
class ManifestReader {
  public:
    explicit ManifestReader(const ManifestValues& v) : values_(v) {}
    const std::string* find(const std::string& key) const {
        for (const auto& [k, v] : values_)
            if (k == key) return &v;
        return nullptr;
    }
    const std::string& text(const std::string& key) const {
        const std::string* v = find(key);
        if (!v) throw std::invalid_argument("tracker." + key + ": missing");
        return *v;
    }
    template <typename T>
    T number(const std::string& key) const {
        const std::string& s = text(key);
        T v{};
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
            throw std::invalid_argument("tracker." + key + ": '" + s + "' is not a number");
        return v;
    }
    bool boolean(const std::string& key) const {
        const std::string& s = text(key);
        if (s != "true" && s != "false") throw std::invalid_argument("tracker." + key + ": '" + s + "' is not true/false");
        return s == "true";
    }
    template <typename E>
    E choice(const std::string& key, std::initializer_list<E> options) const {
        const std::string& s = text(key);
        for (E e : options)
            if (s == ft::to_string(e)) return e;
        throw std::invalid_argument("tracker." + key + ": '" + s + "' is not a known value");
    }

  private:
    const ManifestValues& values_;
};

}  // namespace

ManifestValues tracking_manifest(const TrackingOptions& o) {
    const ft::TrackerConfig& c = o.config;
    ManifestValues v = {{"kind", ft::to_string(o.kind)},
                        {"init", o.init.text()},
                        {"smoothing", o.smoothing ? "true" : "false"},
                        {"max_iterations", std::to_string(c.max_iterations)},
                        {"max_halvings", std::to_string(c.max_halvings)},
                        {"min_improvement", exact(c.min_improvement)},
                        {"lost_factor", exact(c.lost_factor)},
                        {"max_out_of_frame", exact(c.max_out_of_frame)},
                        {"recover", c.recover ? "true" : "false"},
                        {"recovery_starts", std::to_string(c.recovery_starts)},
                        {"head_mm_per_unit", exact(c.head_mm_per_unit)},
                        {"view_policy", ft::to_string(c.view_policy)},
                        {"au_limit", exact(c.au_limit)}};
    if (o.lost_residual) v.emplace_back("lost_residual", exact(*o.lost_residual));
    if (c.camera) {
        v.emplace_back("camera_fx", exact(c.camera->fx));
        v.emplace_back("camera_fy", exact(c.camera->fy));
        v.emplace_back("camera_cx", exact(c.camera->cx));
        v.emplace_back("camera_cy", exact(c.camera->cy));
    }
    return v;
}

TrackingOptions tracking_from_manifest(const ManifestValues& values) {
    const ManifestReader m(values);
    TrackingOptions o;
    ft::TrackerConfig& c = o.config;
    o.kind = m.choice("kind", {ft::TrackerKind::Fixed, ft::TrackerKind::Float});
    const auto init = ft::parse_init_spec(m.text("init"), false);
    if (!init) throw std::invalid_argument("tracker.init: " + init.error());
    o.init = *init;
    o.smoothing = m.boolean("smoothing");
    c.max_iterations = m.number<int>("max_iterations");
    c.max_halvings = m.number<int>("max_halvings");
    c.min_improvement = m.number<double>("min_improvement");
    c.lost_factor = m.number<double>("lost_factor");
    c.max_out_of_frame = m.number<double>("max_out_of_frame");
    c.recover = m.boolean("recover");
    c.recovery_starts = m.number<int>("recovery_starts");
    c.head_mm_per_unit = m.number<double>("head_mm_per_unit");
    c.view_policy = m.choice("view_policy", {ft::ViewPolicy::Hysteresis, ft::ViewPolicy::Overlap});
    c.au_limit = m.number<double>("au_limit");
    if (m.find("lost_residual")) o.lost_residual = m.number<double>("lost_residual");
    if (m.find("camera_fx"))
        c.camera = ft::PinholeCamera{m.number<double>("camera_fx"), m.number<double>("camera_fy"),
                                     m.number<double>("camera_cx"), m.number<double>("camera_cy")};
    return o;
}

TrackingStage::TrackingStage(const tracker::ModelBundle& bundle, TrackingOptions options)
    : bundle_(bundle),
      options_(std::move(options)),
      tracker_(ft::make_tracker(bundle, options_.kind, options_.config)),
      smoother_(ft::default_spans(ft::FaceParams::kPoseDims + bundle.selection.size())) {
    using Kind = ft::InitSpec::Kind;
    if (options_.init.kind == Kind::Gsa) gsa_init_ = read_gsa_params(bundle_, options_.init.gsa_file);
    if (options_.init.kind == Kind::Landmarks)
        throw std::invalid_argument("tracker init 'landmarks': the unit has no landmark files");
    last_sent_ = bundle_.mean_params.to_vector();
}

std::vector<std::string> TrackingStage::au_names() const {
    std::vector<std::string> names;
    for (int i : bundle_.selection.indices())
        names.push_back(bundle_.model.animation_units[static_cast<std::size_t>(i)].key);
    return names;
}

void TrackingStage::begin_take() {
    need_init_ = true;
    smoother_.reset();
    last_sent_ = bundle_.mean_params.to_vector();
    last_view_ = 0;
}

std::vector<double> TrackingStage::output_lag_frames() const {
    std::vector<double> lag;
    const int dims = ft::FaceParams::kPoseDims + bundle_.selection.size();
    for (int k = 0; k < dims; ++k) lag.push_back(options_.smoothing ? smoother_.lag_frames(k) : 0.0);
    return lag;
}

tracker::FaceParams TrackingStage::initial_params(const cv::Mat& first) {
    if (gsa_init_) {
        init_note_ = "tracker initialised from " + options_.init.gsa_file;
        return *gsa_init_;
    }
    const ft::FaceParams m = bundle_.mean_params;
    if (options_.init.kind == ft::InitSpec::Kind::Mean) {
        init_note_ = "tracker initialised at the model's mean parameters";
        return m;
    }
    // The tracker's own multi-start search, as `facecap track --init auto`, so a take's rows can be
    // reproduced on the host.
    const ft::TrackResult best = tracker_->acquire(first);
    char buf[96];
    std::snprintf(buf, sizeof buf, "tracker initialised by the automatic search (45 starts), quality %.3f",
                  best.relative);
    init_note_ = buf;
    return best.params;
}

void TrackingStage::fill_packet(downstream::ParamPacket& packet, const Eigen::VectorXd& p, FrameState state,
                                int view, double residual, int iterations) const {
    packet.state = state;
    packet.view_id = static_cast<std::uint8_t>(view);
    packet.rx = static_cast<float>(p[0]);
    packet.ry = static_cast<float>(p[1]);
    packet.rz = static_cast<float>(p[2]);
    packet.scale = static_cast<float>(p[3]);
    packet.tx = static_cast<float>(p[4]);
    packet.ty = static_cast<float>(p[5]);
    const int aus = static_cast<int>(p.size()) - ft::FaceParams::kPoseDims;
    packet.au_count = static_cast<std::uint8_t>(std::min<int>(aus, static_cast<int>(downstream::kMaxAus)));
    packet.au.fill(0.0f);
    for (int k = 0; k < packet.au_count; ++k)
        packet.au[static_cast<std::size_t>(k)] = static_cast<float>(p[6 + k]);
    packet.residual = static_cast<float>(residual);
    packet.iterations = static_cast<std::uint16_t>(std::clamp(iterations, 0, 65535));
}

void TrackingStage::track(const cv::Mat& luma, session::FrameRow& row, std::vector<double>& params,
                          downstream::ParamPacket& packet) {
    if (need_init_) {
        tracker_->reset(initial_params(luma));
        need_init_ = false;
    }
    tracker_->track(luma, result_);  // the allocation-free entry point: result_ is reused every frame
    const ft::TrackResult& r = result_;
    FrameState state = static_cast<FrameState>(r.state);
    if (options_.lost_residual && r.residual > *options_.lost_residual) state = FrameState::Lost;

    const Eigen::VectorXd p = r.params.to_vector();
    row.state = state;
    row.view = static_cast<std::uint8_t>(r.view);
    row.rx = r.params.pose.rx;
    row.ry = r.params.pose.ry;
    row.rz = r.params.pose.rz;
    row.scale = r.params.pose.scale;
    row.tx = r.params.pose.tx;
    row.ty = r.params.pose.ty;
    row.au.assign(r.params.alpha.begin(), r.params.alpha.end());
    row.residual = static_cast<float>(r.residual);
    row.iterations = static_cast<std::uint16_t>(std::clamp(r.iterations, 0, 65535));
    params.assign(p.data(), p.data() + p.size());

    // Live output: smoothed while tracking, provisional raw values while recovering, the last good
    // values when lost (docs/protocol.md: lost repeats the last good values).
    if (state == FrameState::Tracking) {
        last_sent_ = options_.smoothing ? smoother_.push(p) : p;
        last_view_ = r.view;
        fill_packet(packet, last_sent_, state, r.view, r.residual, r.iterations);
    } else if (state == FrameState::Recovering) {
        fill_packet(packet, p, state, r.view, r.residual, r.iterations);
    } else {
        fill_packet(packet, last_sent_, state, last_view_, r.residual, r.iterations);
    }
}

void TrackingStage::fill_dropped(downstream::ParamPacket& packet) {
    fill_packet(packet, last_sent_, FrameState::Dropped, last_view_, 0.0, 0);
}

LandmarkErrorMeasure::LandmarkErrorMeasure(const tracker::ModelBundle& bundle,
                                           std::filesystem::path points_dir)
    : shaped_(bundle.model, bundle.base(), bundle.selection), points_dir_(std::move(points_dir)) {}

void LandmarkErrorMeasure::add(const std::string& stem, const std::vector<double>& params) {
    if (stem.empty()) return;
    const std::filesystem::path truth_file = points_dir_ / (stem + ".pts");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(truth_file, ec)) return;
    ft::Landmarks truth;
    try {
        truth = ft::read_pts(truth_file);
    } catch (const std::exception&) {
        return;  // a damaged ground-truth file is not scored (the take goes on)
    }
    if (params.empty()) {
        scores_.push_back(ft::score_frame(nullptr, truth));
        return;
    }
    const Eigen::VectorXd p =
        Eigen::Map<const Eigen::VectorXd>(params.data(), static_cast<Eigen::Index>(params.size()));
    const Eigen::Matrix2Xd v = shaped_.project(ft::FaceParams::from_vector(p));
    scores_.push_back(ft::score_frame(&v, truth));
}

std::vector<std::pair<std::string, double>> LandmarkErrorMeasure::summary() const {
    if (scores_.empty()) return {};
    const ft::ErrorSummary s = ft::summarize(scores_);
    return {{"error_frames", s.frames},    {"error_missing", s.missing}, {"error_mean", s.mean},
            {"error_median", s.median},    {"error_p90", s.p90},         {"error_max", s.max},
            {"error_over_0_05", s.over05}, {"error_over_0_10", s.over10}};
}

}  // namespace facecap::daemon
