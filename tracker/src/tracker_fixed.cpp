// The fixed-point product tracker: deterministic projection, integer warp, integer dot products against the
// packed quantised tables, and the fast error and update formulas (docs/tracker.md). No heap allocation per
// evaluation: every buffer is sized in the constructor.
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "facecap/tracker/internal/fixed_dot.hpp"
#include "facecap/tracker/internal/span_warp.hpp"
#include "facecap/tracker/tracker.hpp"
#include "facecap/tracker/warp.hpp"

namespace facecap::tracker {
namespace {

class FixedTracker final : public Tracker {
  public:
    FixedTracker(const ModelBundle& b, TrackerConfig c, internal::Isa isa) : Tracker(b, c), isa_(isa) {
        if (!internal::isa_available(isa))
            throw std::invalid_argument(std::string("fixed tracker: ") + internal::to_string(isa) +
                                        " kernels not available on this CPU");
        if (b.quantized.size() != b.views.size())
            throw std::invalid_argument("bundle without quantised tables");
        std::size_t max_padded = 0;
        for (std::size_t i = 0; i < b.views.size(); ++i) {
            if (b.quantized[i].pixels != b.views[i].lut.pixel_count())
                throw std::invalid_argument("bundle: quantised tables do not match the view's lookup table");
            warps_.emplace_back(b.views[i].lut, isa);
            packed_.push_back(internal::pack_view(b.quantized[i], warps_.back().order()));
            max_padded = std::max(max_padded, static_cast<std::size_t>(packed_.back().padded_pixels()));
        }
        // Zeros past the view's pixels: the warp writes only pixel_count() samples.
        samples_ = internal::AlignedI16(max_padded);
        q16_.resize(2 * static_cast<std::size_t>(b.model.vertex_count()));
        verts_.resize(2, b.model.vertex_count());
    }

  protected:
    void project_impl(const Eigen::VectorXd& p, Eigen::Matrix2Xd& out) override {
        project_deterministic(shaped_, p, out);
    }

    double error_impl(const cv::Mat& frame, int view, const Eigen::VectorXd& p, int& out_of_frame) override {
        const ViewModel& v = bundle_.views[static_cast<std::size_t>(view)];
        const internal::PackedView& pv = packed_[static_cast<std::size_t>(view)];
        project_deterministic(shaped_, p, verts_);
        vertices_to_q16(verts_, q16_);
        // warp_fixed's samples in the order of the view's packed tables.
        const WarpResult w = warps_[static_cast<std::size_t>(view)].warp(frame, q16_, v.lut, samples_.data());
        out_of_frame = w.out_of_frame;
        if (!w.ok()) return std::numeric_limits<double>::infinity();
        return internal::packed_error(pv, v.cx, samples_.data(), state_, isa_);
    }

    // dp = U' (j' - x-bar) from the samples and sums error_impl left behind.
    void update_impl(int view, Eigen::VectorXd& dp) override {
        internal::packed_update(packed_[static_cast<std::size_t>(view)], samples_.data(), state_, dp.data(),
                                isa_);
    }

  private:
    internal::Isa isa_;
    std::vector<internal::ViewWarp> warps_;
    std::vector<internal::PackedView> packed_;
    internal::AlignedI16 samples_;
    internal::FixedEvalState state_;  // of the last error_impl
    std::vector<std::int32_t> q16_;
    Eigen::Matrix2Xd verts_;
};

}  // namespace

namespace internal {
std::unique_ptr<Tracker> make_fixed_tracker(const ModelBundle& bundle, TrackerConfig config,
                                            Isa isa) {
    return std::unique_ptr<Tracker>(new FixedTracker(bundle, config, isa));
}
}  // namespace internal

std::unique_ptr<Tracker> make_tracker(const ModelBundle& bundle, TrackerKind kind, TrackerConfig config) {
    extern std::unique_ptr<Tracker> make_float_tracker(const ModelBundle&, TrackerConfig);
    return kind == TrackerKind::Float
               ? make_float_tracker(bundle, config)
               : internal::make_fixed_tracker(bundle, config, internal::best_isa());
}

}  // namespace facecap::tracker
