// The tracker benchmarks' fixture and the conventional baseline tracker (benchmark suite only, not shipped).
#include "tracker_bench_fixture.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/internal/fixed_dot.hpp"
#include "facecap/tracker/texture_model.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::bench {
namespace ft = facecap::tracker;

std::string data_dir() {
    const char* env = std::getenv("FACECAP_DATA");
    return env && *env ? env : FACECAP_DATA;
}

namespace {

std::string frame_path(const std::string& data, const char* dir, int i, const char* ext) {
    char n[96];
    std::snprintf(n, sizeof n, "/talking_face/%s/franck_%05d.%s", dir, i, ext);
    return data + n;
}

std::string read_text(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error(path + ": cannot open");
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

}  // namespace

ft::ModelBundle train_talking_face_bundle(const std::string& data) {
    const std::string wfm = read_text(data + "/candide3/candide3.wfm");
    const ft::CandideModel model = ft::CandideModel::parse(wfm, "candide3.wfm");
    const ft::AuSelection aus = ft::AuSelection::thesis_six(model);
    std::vector<ft::Landmarks> lms;
    std::vector<int> idx;
    for (int i = 0; i < 500; i += 20) {
        idx.push_back(i);
        lms.push_back(ft::read_pts(frame_path(data, "points", i, "pts")));
    }
    ft::AdaptOptions opt;
    opt.aus = aus;
    const ft::PersonFit fit = ft::adapt_person(model, lms, opt);
    const Eigen::Matrix3Xd base = ft::person_base(model, fit.shape);
    std::vector<ft::TrainingSample> samples;
    for (std::size_t k = 0; k < idx.size(); ++k) {
        ft::TrainingSample s;
        s.name = "franck_" + std::to_string(idx[k]);
        s.frame = hal::read_luma(frame_path(data, "images", idx[k], "jpg"));
        s.base = base;
        s.params = {fit.images[k].pose, fit.images[k].alpha};
        samples.push_back(std::move(s));
    }
    ft::BundleOptions bo;
    bo.name = "bench";
    bo.created = "2026-01-01T00:00:00Z";
    return ft::train_bundle(wfm, aus.to_string(model), fit.shape, samples, bo);
}

const TrackerBench& TrackerBench::get() {
    static const std::unique_ptr<TrackerBench> fixture = [] {
        auto t = std::make_unique<TrackerBench>();
        const std::string data = data_dir();
        const char* model = std::getenv("FACECAP_MODEL");
        if (model && *model) {
            t->bundle = ft::load_bundle(model);
            t->bundle_source = model;
        } else {
            t->bundle = train_talking_face_bundle(data);
            t->bundle_source = "trained on Talking Face 0:500:20";
        }
        const char* nf = std::getenv("FACECAP_BENCH_FRAMES");
        const int frames = nf && *nf ? std::max(2, std::atoi(nf)) : 100;
        for (int i = 0; i < frames; ++i) {
            t->frames.push_back(hal::read_luma(frame_path(data, "images", i, "jpg")));
            t->truth.push_back(ft::read_pts(frame_path(data, "points", i, "pts")));
        }
        ft::AdaptOptions opt;
        opt.aus = t->bundle.selection;
        const ft::ImageFit f = ft::fit_image(t->bundle.model, t->bundle.shape, t->truth.front(), opt);
        t->start = {f.pose, f.alpha};
        auto ref = ft::make_tracker(t->bundle, ft::TrackerKind::Float);
        ref->reset(t->start);
        for (const auto& fr : t->frames) t->reference.push_back(ref->track(fr).params);
        return t;
    }();
    return *fixture;
}

const char* to_string(Kind k) {
    switch (k) {
        case Kind::Baseline:
            return "baseline";
        case Kind::Float:
            return "float";
        case Kind::Fixed:
            return "fixed";
        case Kind::FixedScalar:
            return "fixed-scalar";
        case Kind::FixedSse2:
            return "fixed-sse2";
        case Kind::FixedNeon:
            return "fixed-neon";
    }
    return "?";
}

bool is_fixed(Kind k) {
    return k != Kind::Baseline && k != Kind::Float;
}

tracker::internal::Isa isa_of(Kind k) {
    using tracker::internal::Isa;
    return k == Kind::FixedScalar ? Isa::Scalar
           : k == Kind::FixedSse2 ? Isa::Sse2
           : k == Kind::FixedNeon ? Isa::Neon
                                  : tracker::internal::best_isa();
}

std::unique_ptr<ft::Tracker> make_bench_tracker(const ft::ModelBundle& b, Kind k) {
    namespace fi = ft::internal;
    switch (k) {
        case Kind::Baseline:
            return make_baseline_tracker(b);
        case Kind::Float:
            return ft::make_tracker(b, ft::TrackerKind::Float);
        case Kind::Fixed:
            return ft::make_tracker(b, ft::TrackerKind::Fixed);
        case Kind::FixedScalar:
        case Kind::FixedSse2:
        case Kind::FixedNeon:
            if (!fi::isa_available(isa_of(k))) return nullptr;
            return fi::make_fixed_tracker(b, {}, isa_of(k));
    }
    return nullptr;
}

// ---- Baseline ----

BaselineWarp::BaselineWarp(const ft::ViewModel& view) : view_(view) {
    const auto& face = view.face;
    const cv::Mat& owner = face.owner();
    normalized_ = cv::Mat::zeros(face.height(), face.width(), CV_8UC1);
    const auto tris = face.triangles();
    for (int t = 0; t < static_cast<int>(tris.size()); ++t) {
        const auto& tr = tris[static_cast<std::size_t>(t)];
        Tri x{tr[0], tr[1], tr[2], {}, {}};
        double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
        for (int v : {tr[0], tr[1], tr[2]}) {
            x0 = std::min(x0, face.vertices()(0, v)), x1 = std::max(x1, face.vertices()(0, v));
            y0 = std::min(y0, face.vertices()(1, v)), y1 = std::max(y1, face.vertices()(1, v));
        }
        const cv::Rect full(0, 0, face.width(), face.height());
        x.box =
            cv::Rect(cv::Point(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0))),
                     cv::Point(static_cast<int>(std::ceil(x1)) + 1, static_cast<int>(std::ceil(y1)) + 1)) &
            full;
        if (x.box.empty()) continue;
        cv::Mat m;
        cv::compare(owner(x.box), cv::Scalar(t), m, cv::CMP_EQ);
        if (cv::countNonZero(m) == 0) continue;
        x.mask = m;
        tris_.push_back(x);
    }
    for (const auto& xy : view.lut.pixel_xy())
        gather_.push_back(xy[1] * static_cast<int>(normalized_.step[0]) + xy[0]);
}

void BaselineWarp::warp(const cv::Mat& frame, const Eigen::Matrix2Xd& src, Eigen::VectorXf& j) {
    const auto& dst = view_.face.vertices();
    for (const Tri& t : tris_) {
        cv::Point2f d[3], s[3];
        const int v[3] = {t.a, t.b, t.c};
        for (int k = 0; k < 3; ++k) {
            d[k] = cv::Point2f(static_cast<float>(dst(0, v[k]) - t.box.x),
                               static_cast<float>(dst(1, v[k]) - t.box.y));
            s[k] = cv::Point2f(static_cast<float>(src(0, v[k])), static_cast<float>(src(1, v[k])));
        }
        // Box pixel -> frame coordinate, used as the inverse map.
        const cv::Mat m = cv::getAffineTransform(d, s);
        cv::warpAffine(frame, patch_, m, t.box.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                       cv::BORDER_REPLICATE);
        cv::Mat roi = normalized_(t.box);
        patch_.copyTo(roi, t.mask);
    }
    j.resize(static_cast<Eigen::Index>(gather_.size()));
    const std::uint8_t* p = normalized_.ptr<std::uint8_t>(0);
    for (std::size_t i = 0; i < gather_.size(); ++i) j[static_cast<Eigen::Index>(i)] = p[gather_[i]];
}

double baseline_error(const ft::TextureModel& t, const Eigen::VectorXf& j, Eigen::VectorXf& d,
                      Eigen::VectorXf& c, Eigen::VectorXf& r) {
    d = j - t.mean;
    c.noalias() = t.modes.transpose() * d;
    r = d;
    r.noalias() -= t.modes * c;
    return static_cast<double>(r.squaredNorm());
}

namespace {

class BaselineTracker final : public ft::Tracker {
  public:
    explicit BaselineTracker(const ft::ModelBundle& b) : Tracker(b, {}) {
        for (const auto& v : b.views) warps_.emplace_back(v);
    }

  protected:
    void project_impl(const Eigen::VectorXd& p, Eigen::Matrix2Xd& out) override {
        out = shaped_.project(ft::FaceParams::from_vector(p));
    }
    double error_impl(const cv::Mat& frame, int view, const Eigen::VectorXd& p, int& out_of_frame) override {
        const ft::ViewModel& v = bundle_.views[static_cast<std::size_t>(view)];
        project_impl(p, verts_);
        // The loss rule's out-of-frame count, estimated from the vertices (a conventional tracker has no
        // per-sample flag); Talking Face never leaves the frame.
        int outside = 0;
        for (Eigen::Index i = 0; i < verts_.cols(); ++i) {
            const bool in = verts_(0, i) >= 0 && verts_(0, i) <= frame.cols - 1 && verts_(1, i) >= 0 &&
                            verts_(1, i) <= frame.rows - 1;
            outside += in ? 0 : 1;
        }
        out_of_frame = static_cast<int>(static_cast<long>(outside) * v.lut.pixel_count() / verts_.cols());
        warps_[static_cast<std::size_t>(view)].warp(frame, verts_, j_);
        if (!ft::normalize_texture(j_)) return std::numeric_limits<double>::infinity();
        return v.cx * baseline_error(v.texture, j_, d_, c_, r_);
    }
    // Like the product trackers, the update only for accepted steps (equal work).
    void update_impl(int view, Eigen::VectorXd& dp) override {
        u_.noalias() = bundle_.views[static_cast<std::size_t>(view)].update * r_;
        dp = u_.cast<double>();
    }

  private:
    std::vector<BaselineWarp> warps_;
    Eigen::Matrix2Xd verts_;
    Eigen::VectorXf j_, d_, c_, r_, u_;
};

}  // namespace

std::unique_ptr<ft::Tracker> make_baseline_tracker(const ft::ModelBundle& b) {
    return std::make_unique<BaselineTracker>(b);
}

}  // namespace facecap::bench
