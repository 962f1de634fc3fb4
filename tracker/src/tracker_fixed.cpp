// The fixed-point product tracker: deterministic projection, integer warp, integer dot products against the
// quantised tables, and the fast error and update formulas (docs/tracker.md).
#include <cmath>
#include <memory>

#include "facecap/tracker/internal/fixed_dot.hpp"
#include "facecap/tracker/tracker.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker {
namespace {

class FixedTracker final : public Tracker {
public:
    FixedTracker(const ModelBundle& b, TrackerConfig c) : Tracker(b, c) {
        std::size_t max_pixels = 0;
        for (const auto& v : b.views) max_pixels = std::max(max_pixels, static_cast<std::size_t>(v.lut.pixel_count()));
        samples_.resize(max_pixels);
        centred_.resize(max_pixels);
        q16_.resize(2 * static_cast<std::size_t>(b.model.vertex_count()));
        verts_.resize(2, b.model.vertex_count());
        if (b.quantized.size() != b.views.size()) throw std::invalid_argument("bundle without quantised tables");
    }

protected:
    void project_impl(const Eigen::VectorXd& p, Eigen::Matrix2Xd& out) override { project_deterministic(shaped_, p, out); }

    double evaluate_impl(const cv::Mat& frame, int view, const Eigen::VectorXd& p, Eigen::VectorXd& dp,
                         int& out_of_frame) override {
        const ViewModel& v = bundle_.views[static_cast<std::size_t>(view)];
        const QuantizedView& q = bundle_.quantized[static_cast<std::size_t>(view)];
        project_deterministic(shaped_, p, verts_);
        vertices_to_q16(verts_, q16_);
        const WarpResult w = warp_fixed(frame, q16_, v.lut, samples_.data());
        out_of_frame = w.out_of_frame;
        dp.setZero(p.size());
        if (!w.ok()) return std::numeric_limits<double>::infinity();
        const double e = internal::fast_error_and_update(q, v.cx, samples_.data(), centred_.data(), dp.data());
        return e;
    }

private:
    std::vector<std::int16_t> samples_, centred_;
    std::vector<std::int32_t> q16_;
    Eigen::Matrix2Xd verts_;
};

}  // namespace

std::unique_ptr<Tracker> make_fixed_tracker(const ModelBundle& bundle, TrackerConfig config) {
    return std::unique_ptr<Tracker>(new FixedTracker(bundle, config));
}

std::unique_ptr<Tracker> make_tracker(const ModelBundle& bundle, TrackerKind kind, TrackerConfig config) {
    extern std::unique_ptr<Tracker> make_float_tracker(const ModelBundle&, TrackerConfig);
    return kind == TrackerKind::Float ? make_float_tracker(bundle, config) : make_fixed_tracker(bundle, config);
}

}  // namespace facecap::tracker
