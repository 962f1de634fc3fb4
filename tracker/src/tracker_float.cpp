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

    double evaluate_impl(const cv::Mat& frame, int view, const Eigen::VectorXd& p, Eigen::VectorXd& dp,
                         int& out_of_frame) override {
        const ViewModel& v = bundle_.views[static_cast<std::size_t>(view)];
        // j(i, p): the frame warped into the normalised face at s(p), DC-removed, unit norm.
        const Eigen::Matrix2Xd verts = shaped_.project(FaceParams::from_vector(p));
        Eigen::VectorXf j(v.lut.pixel_count());
        const WarpResult w = warp_float_bilinear(frame, verts, v.lut, j.data());
        out_of_frame = w.out_of_frame;
        if (!w.ok() || !normalize_texture(j)) {
            dp.setZero(p.size());
            return std::numeric_limits<double>::infinity();
        }
        // r = j - x(i, p) with x = x-bar + X X^T (j - x-bar); e = c_x ||r||^2; dp = U r.
        const Eigen::VectorXf r = v.texture.residual(j);
        dp = (v.update * r).cast<double>();
        return v.cx * static_cast<double>(r.squaredNorm());
    }
};

}  // namespace

std::unique_ptr<Tracker> make_float_tracker(const ModelBundle& bundle, TrackerConfig config) {
    return std::unique_ptr<Tracker>(new FloatTracker(bundle, config));
}

}  // namespace facecap::tracker
