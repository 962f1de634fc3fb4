// AAA iteration loop, view choice, loss detection and multi-start recovery, shared by both implementations.
#include "facecap/tracker/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "facecap/tracker/internal/det_projection.hpp"

namespace facecap::tracker {

namespace {
// TrackerConfig::au_limit: every AU of p into [-limit, limit]; limit <= 0 leaves p as it is.
void limit_aus(Eigen::VectorXd& p, double limit) {
    if (limit <= 0) return;
    for (Eigen::Index j = FaceParams::kPoseDims; j < p.size(); ++j) p[j] = std::clamp(p[j], -limit, limit);
}
}  // namespace

const char* to_string(TrackState s) {
    switch (s) {
        case TrackState::Tracking: return "tracking";
        case TrackState::Lost: return "lost";
        case TrackState::Recovering: return "recovering";
    }
    return "?";
}

const char* to_string(TrackerKind k) { return k == TrackerKind::Float ? "float" : "fixed"; }

Tracker::Tracker(const ModelBundle& bundle, TrackerConfig config)
    : bundle_(bundle), config_(config), shaped_(bundle.model, bundle.base(), bundle.selection) {
    if (config_.camera) shaped_.set_camera(*config_.camera);
    for (const auto& v : bundle.views) train_residual_.push_back(v.train_residual);
    vertices_.resize(2, bundle.model.vertex_count());
    current_ = last_good_ = bundle.mean_params;
    view_ = choose_view(current_.pose.ry, -1);
}

void Tracker::reset(const FaceParams& p) {
    current_ = last_good_ = p;
    view_ = choose_view(p.pose.ry, -1);
    lost_ = false;
}

int Tracker::choose_view(double yaw, int current) const {
    const auto& views = bundle_.views;
    if (current >= 0 && current < static_cast<int>(views.size()) && yaw >= views[current].spec.yaw_min &&
        yaw <= views[current].spec.yaw_max)
        return current;
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int i = 0; i < static_cast<int>(views.size()); ++i) {
        const auto& s = views[static_cast<std::size_t>(i)].spec;
        const bool inside = yaw >= s.yaw_min && yaw <= s.yaw_max;
        const double d = std::abs(yaw - s.yaw) - (inside ? 1000.0 : 0.0);
        if (d < best_d) best_d = d, best = i;
    }
    return best;
}

const Eigen::Matrix2Xd& Tracker::project(const Eigen::VectorXd& p) {
    project_impl(p, vertices_);
    return vertices_;
}

double Tracker::evaluate(const cv::Mat& frame, int view, const Eigen::VectorXd& p, Eigen::VectorXd& dp, int* oof) {
    const double e = error(frame, view, p, oof);
    update(dp);
    return e;
}

double Tracker::error(const cv::Mat& frame, int view, const Eigen::VectorXd& p, int* oof) {
    int o = 0;
    update_params_ = static_cast<int>(p.size());
    update_view_ = -1;
    if (!(p[3] > 0)) {  // a non-positive scale is no face
        if (oof) *oof = 0;
        return std::numeric_limits<double>::infinity();
    }
    const double e = error_impl(frame, view, p, o);
    if (std::isfinite(e)) update_view_ = view;
    if (oof) *oof = o;
    return e;
}

void Tracker::update(Eigen::VectorXd& dp) {
    if (update_view_ < 0) {
        dp.setZero(update_params_);
        return;
    }
    dp.resize(update_params_);
    update_impl(update_view_, dp);
}

TrackResult Tracker::fit(const cv::Mat& frame, const FaceParams& start, int view) {
    TrackResult res;
    fit(frame, start, view, res);
    return res;
}

void Tracker::fit(const cv::Mat& frame, const FaceParams& start, int view, TrackResult& res) {
    Eigen::VectorXd& p = fit_p_;
    Eigen::VectorXd &dp = fit_dp_, &cand = fit_cand_;
    start.to_vector(p);  // before res is written: start may be res.params
    limit_aus(p, config_.au_limit);  // a start from elsewhere (landmarks, GSA) is brought inside the limit too
    dp.resize(p.size()), cand.resize(p.size());
    res.state = TrackState::Tracking;
    res.view = view;
    res.iterations = 0;
    int oof = 0;
    double e = evaluate(frame, view, p, dp, &oof);
    res.evaluations = 1;
    for (int it = 0; it < config_.max_iterations; ++it) {
        bool accepted = false, small_step = false;
        double step = 1.0;
        for (int k = 0; k <= config_.max_halvings; ++k, step *= 0.5) {
            cand = p + step * dp;
            limit_aus(cand, config_.au_limit);
            int oof2 = 0;
            const double e2 = error(frame, view, cand, &oof2);
            ++res.evaluations;
            if (e2 <= e) {
                p.swap(cand);
                update(dp);  // only an accepted step needs its update
                small_step = e - e2 < config_.min_improvement * e;
                e = e2;
                oof = oof2;
                accepted = true;
                break;
            }
        }
        if (!accepted) break;
        ++res.iterations;
        if (small_step || dp.isZero(0)) break;
    }
    res.params.assign(p);
    res.residual = e;
    const double cx = bundle_.views[static_cast<std::size_t>(view)].cx;
    res.relative = e / (cx * train_residual_[static_cast<std::size_t>(view)]);
    res.out_of_frame = oof;
}

TrackResult Tracker::track(const cv::Mat& frame) {
    TrackResult res;
    track(frame, res);
    return res;
}

void Tracker::track(const cv::Mat& frame, TrackResult& res) {
    fit_views(frame, current_, view_, res);  // view choice (view_policy.cpp)
    const int pixels = bundle_.views[static_cast<std::size_t>(view_)].lut.pixel_count();
    const bool bad = !(res.relative <= config_.lost_factor) ||
                     res.out_of_frame > config_.max_out_of_frame * pixels;
    if (!bad) {
        res.state = lost_ ? TrackState::Recovering : TrackState::Tracking;
        lost_ = false;
        current_ = res.params;
        last_good_ = res.params;
        return;
    }
    if (config_.recover) {
        TrackResult r = recover(frame);  // may allocate (a lost frame)
        r.evaluations += res.evaluations;
        if (r.state == TrackState::Recovering) {
            lost_ = false;
            current_ = last_good_ = r.params;
            view_ = r.view;
            res = r;
            return;
        }
        res.evaluations = r.evaluations;
    }
    // Lost: report the last good parameters and start from them next time.
    lost_ = true;
    res.state = TrackState::Lost;
    current_ = last_good_;
}

TrackResult Tracker::acquire(const cv::Mat& frame) {
    TrackResult best;
    best.relative = std::numeric_limits<double>::infinity();
    int evals = 0;
    const FaceParams& m = bundle_.mean_params;
    for (double scale : {0.8, 1.0, 1.25})
        for (double dy : {-0.15, 0.0, 0.15})
            for (double dx : {-0.2, -0.1, 0.0, 0.1, 0.2}) {
                FaceParams s = m;
                s.pose.scale *= scale;
                s.pose.tx = frame.cols * (0.5 + dx);
                s.pose.ty = frame.rows * (0.5 + dy);
                TrackResult r = fit(frame, s, choose_view(s.pose.ry, -1));
                evals += r.evaluations;
                if (r.relative < best.relative) best = r;
            }
    best.evaluations = evals;
    best.state = best.relative <= config_.lost_factor ? TrackState::Recovering : TrackState::Lost;
    return best;
}

TrackResult Tracker::recover(const cv::Mat& frame) {
    // Starts around the last good pose and at the model's mean pose placed where the face was.
    std::vector<FaceParams> starts;
    const FaceParams& g = last_good_;
    starts.push_back(g);
    FaceParams mean = bundle_.mean_params;
    mean.pose.tx = g.pose.tx, mean.pose.ty = g.pose.ty, mean.pose.scale = g.pose.scale;
    starts.push_back(mean);
    starts.push_back(bundle_.mean_params);
    const double d = 0.25 * g.pose.scale;  // ~ a third of the eye distance
    for (auto [dx, dy] : {std::pair{d, 0.0}, {-d, 0.0}, {0.0, d}, {0.0, -d}}) {
        FaceParams s = mean;
        s.pose.tx += dx, s.pose.ty += dy;
        starts.push_back(s);
    }
    for (double f : {0.85, 1.15}) {
        FaceParams s = mean;
        s.pose.scale *= f;
        starts.push_back(s);
    }
    if (static_cast<int>(starts.size()) > config_.recovery_starts) starts.resize(static_cast<std::size_t>(config_.recovery_starts));

    TrackResult best;
    best.relative = std::numeric_limits<double>::infinity();
    int evals = 0;
    for (const auto& s : starts) {
        const int view = choose_view(s.pose.ry, -1);
        TrackResult r = fit(frame, s, view);
        evals += r.evaluations;
        const int pixels = bundle_.views[static_cast<std::size_t>(view)].lut.pixel_count();
        if (r.out_of_frame > config_.max_out_of_frame * pixels) continue;
        if (r.relative < best.relative) best = r;
    }
    best.evaluations = evals;
    best.state = best.relative <= config_.lost_factor ? TrackState::Recovering : TrackState::Lost;
    return best;
}

void project_deterministic(const ShapedModel& shaped, const Eigen::VectorXd& p, Eigen::Matrix2Xd& out) {
    if (const PinholeCamera* cam = shaped.camera()) return project_deterministic_pinhole(shaped, p, *cam, out);
    const internal::DetRotation r = internal::det_mirrored_rotation(p);
    const double s = p[3], tx = p[4], ty = p[5];
    const int n = static_cast<int>(shaped.base().cols());
    for (int i = 0; i < n; ++i) {
        double x, y, z;
        internal::det_deformed_vertex(shaped, p, i, x, y, z);
        out(0, i) = s * (r.r00 * x + r.r01 * y + r.r02 * z) + tx;
        out(1, i) = s * (r.r10 * x + r.r11 * y + r.r12 * z) + ty;
    }
}

}  // namespace facecap::tracker
