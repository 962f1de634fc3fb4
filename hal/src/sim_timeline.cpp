#include "facecap/hal/sim_timeline.hpp"

#include <algorithm>

namespace facecap::hal {

void SimTimeline::frame(std::uint64_t sequence) {
    std::lock_guard lock(mu_);
    last_ = last_ ? std::max(*last_, sequence) : sequence;
}

void SimTimeline::end_of_stream() {
    std::lock_guard lock(mu_);
    ended_ = true;
}

std::optional<std::uint64_t> SimTimeline::last_frame() const {
    std::lock_guard lock(mu_);
    return last_;
}

bool SimTimeline::ended() const {
    std::lock_guard lock(mu_);
    return ended_;
}

namespace {

class AnnouncingCamera final : public Camera {
  public:
    AnnouncingCamera(std::unique_ptr<Camera> inner, std::shared_ptr<SimTimeline> timeline)
        : inner_(std::move(inner)), timeline_(std::move(timeline)) {
        config_ = inner_->config();
    }
    std::string_view backend() const override { return inner_->backend(); }
    std::string describe() const override { return inner_->describe(); }
    CameraConfig configure(const CameraConfig& wanted) override { return config_ = inner_->configure(wanted); }
    void start() override { inner_->start(); }
    void stop() override { inner_->stop(); }
    CaptureStatus next(Frame& out, Nanos timeout_ns) override {
        const CaptureStatus st = inner_->next(out, timeout_ns);
        stats_ = inner_->stats();
        last_error_ = inner_->last_error();
        // An unreadable frame keeps its slot: a script's frame:N counts it like any other.
        if (st == CaptureStatus::ok || (st == CaptureStatus::error && out.unreadable))
            timeline_->frame(out.sequence);
        if (st == CaptureStatus::end_of_stream) timeline_->end_of_stream();
        return st;
    }

  private:
    std::unique_ptr<Camera> inner_;
    std::shared_ptr<SimTimeline> timeline_;
};

}  // namespace

std::unique_ptr<Camera> announce_frames(std::unique_ptr<Camera> camera, std::shared_ptr<SimTimeline> timeline) {
    return std::make_unique<AnnouncingCamera>(std::move(camera), std::move(timeline));
}

}  // namespace facecap::hal
