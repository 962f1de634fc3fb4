// The float reference tracker: the thesis formulas written plainly with Eigen (the oracle, never optimised).
#include <memory>

#include "facecap/tracker/texture_model.hpp"
#include "facecap/tracker/tracker.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker {
namespace {

class FloatTracker final : public Tracker {
public:
    FloatTracker(const ModelBundle& b, TrackerConfig c) : Tracker(b, c) {}

protected:
    void project_impl(const Eigen::VectorXd& p, Eigen::Matrix2Xd& out) override {
        out = shaped_.project(FaceParams::from_vector(p));
    }

    double error_impl(const cv::Mat& frame, int view, const Eigen::VectorXd& p, int& out_of_frame) override {
        const ViewModel& v = bundle_.views[static_cast<std::size_t>(view)];
        // j(i, p): the frame warped into the normalised face at s(p), DC-removed, unit norm.
        const Eigen::Matrix2Xd verts = shaped_.project(FaceParams::from_vector(p));
        Eigen::VectorXf j(v.lut.pixel_count());
        const WarpResult w = warp_float_bilinear(frame, verts, v.lut, j.data());
        out_of_frame = w.out_of_frame;
        if (!w.ok() || !normalize_texture(j)) return std::numeric_limits<double>::infinity();
        // r = j - x(i, p) with x = x-bar + X X^T (j - x-bar); e = c_x ||r||^2.
        r_ = v.texture.residual(j);
        return v.cx * static_cast<double>(r_.squaredNorm());
    }

    void update_impl(int view, Eigen::VectorXd& dp) override {  // dp = U r
        dp = (bundle_.views[static_cast<std::size_t>(view)].update * r_).cast<double>();
    }

private:
    Eigen::VectorXf r_;  // the last residual
};

}  // namespace

std::unique_ptr<Tracker> make_float_tracker(const ModelBundle& bundle, TrackerConfig config) {
    return std::unique_ptr<Tracker>(new FloatTracker(bundle, config));
}

}  // namespace facecap::tracker
