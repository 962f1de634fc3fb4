// Board file -> configured HAL camera and GPIO.
#include "facecap/board/factory.hpp"

#include <optional>

#include "facecap/hal/sim_timeline.hpp"

namespace facecap::board {
namespace {

class UndistortingCamera final : public hal::Camera {
  public:
    UndistortingCamera(std::unique_ptr<hal::Camera> inner, const Calibration& c)
        : inner_(std::move(inner)), calibration_(c) {
        config_ = inner_->config();
        if (config_.width > 0) undistorter_.emplace(calibration_, cv::Size(config_.width, config_.height));
    }
    std::string_view backend() const override { return inner_->backend(); }
    std::string describe() const override { return inner_->describe() + " (undistorted)"; }
    hal::CameraConfig configure(const hal::CameraConfig& wanted) override {
        config_ = inner_->configure(wanted);
        undistorter_.emplace(calibration_, cv::Size(config_.width, config_.height));
        return config_;
    }
    void start() override { inner_->start(); }
    void stop() override { inner_->stop(); }
    hal::CaptureStatus next(hal::Frame& out, hal::Nanos timeout_ns) override {
        const hal::CaptureStatus st = inner_->next(out, timeout_ns);
        stats_ = inner_->stats();
        last_error_ = inner_->last_error();
        if (st != hal::CaptureStatus::ok) return st;
        if (scratch_.u && scratch_.u->refcount > 1) scratch_ = cv::Mat();
        undistorter_->apply(out.luma, scratch_);
        out.luma = scratch_;
        out.buffer.reset();  // the copy is ours: the capture buffer goes back now
        return st;
    }

  private:
    std::unique_ptr<hal::Camera> inner_;
    Calibration calibration_;
    std::optional<Undistorter> undistorter_;
    cv::Mat scratch_;
};

hal::ButtonBias bias_of(const std::string& s) {
    if (s == "pull-down") return hal::ButtonBias::pull_down;
    if (s == "disabled") return hal::ButtonBias::disabled;
    if (s == "as-is") return hal::ButtonBias::as_is;
    return hal::ButtonBias::pull_up;
}

}  // namespace

hal::CameraConfig camera_config(const BoardConfig& board) {
    hal::CameraConfig c;
    c.width = static_cast<int>(board.integer("camera.width"));
    c.height = static_cast<int>(board.integer("camera.height"));
    c.fps = board.number("camera.fps");
    c.pixel_format =
        hal::parse_pixel_format(board.text("camera.pixel_format")).value_or(hal::PixelFormat::automatic);
    c.buffer_count = static_cast<int>(board.integer("camera.buffers"));
    c.controls = camera_controls(board);
    return c;
}

hal::CameraOptions camera_options(const BoardConfig& board, hal::Clock& clock,
                                  std::shared_ptr<hal::FrameGenerator> synthetic) {
    hal::CameraOptions o;
    o.clock = &clock;
    const std::string backend = board.text("camera.backend");
    o.device = backend == "sim" ? board.text_or("camera.sim.path", "") : board.text("camera.device");
    o.generator = std::move(synthetic);
    o.loop = board.boolean("camera.sim.loop");
    o.pacing = board.text("camera.sim.pacing") == "asfast" ? hal::SimPacing::asfast : hal::SimPacing::clock;
    o.frame_step = static_cast<std::uint32_t>(board.integer("camera.frame_step"));
    o.max_frames = static_cast<std::uint64_t>(board.integer("camera.max_frames"));
    if (board.boolean("camera.paced")) o.request_rate_hz = board.number("camera.fps") * o.frame_step;
    return o;
}

std::unique_ptr<hal::Camera> make_camera(const BoardConfig& board, hal::Clock& clock,
                                         std::shared_ptr<hal::FrameGenerator> synthetic) {
    const std::string backend = board.text("camera.backend");
    if (backend == "sim" && board.text("camera.sim.source") == "synthetic" && !synthetic)
        throw BoardError(board.file().string(), "camera.sim.source",
                         "is synthetic but the application gave no frame generator");
    if (backend != "sim" && synthetic)
        throw BoardError(board.file().string(), "camera.backend",
                         "a synthetic source needs the sim camera, not " + backend);
    std::unique_ptr<hal::Camera> camera;
    try {
        camera = hal::create_camera(backend, camera_options(board, clock, std::move(synthetic)));
        camera->configure(camera_config(board));
    } catch (const hal::CameraError& e) {
        throw hal::CameraError(board.file().string() + ": " + e.what());
    }
    if (board.boolean("calibration.enabled")) {
        try {
            return make_undistorting_camera(std::move(camera), calibration_from_board(board));
        } catch (const std::invalid_argument& e) {
            throw BoardError(board.file().string(), "calibration", e.what());
        }
    }
    return camera;
}

std::unique_ptr<hal::Camera> make_undistorting_camera(std::unique_ptr<hal::Camera> inner,
                                                      const Calibration& calibration) {
    return std::make_unique<UndistortingCamera>(std::move(inner), calibration);
}

hal::GpioOptions gpio_options(const BoardConfig& board, hal::Clock& clock) {
    hal::GpioOptions o;
    o.clock = &clock;
    o.chip = board.text("gpio.chip");
    o.button_line = board.has("gpio.button.line") ? static_cast<int>(board.integer("gpio.button.line")) : -1;
    o.button_active_low = board.boolean("gpio.button.active_low");
    o.button_bias = bias_of(board.text("gpio.button.bias"));
    o.debounce_ns = board.integer("gpio.button.debounce_ms") * 1'000'000;
    o.led_line = board.has("gpio.led.line") ? static_cast<int>(board.integer("gpio.led.line")) : -1;
    o.led_active_low = board.boolean("gpio.led.active_low");
    o.consumer = "facecap:" + board.text("unit.id");
    o.sim_script = board.text("gpio.sim.script");
    return o;
}

namespace {
std::unique_ptr<hal::Gpio> open_gpio(const BoardConfig& board, const hal::GpioOptions& options) {
    try {
        return hal::create_gpio(board.text("gpio.backend"), options);
    } catch (const hal::GpioError& e) {
        throw hal::GpioError(board.file().string() + ": " + e.what());
    }
}
}  // namespace

std::unique_ptr<hal::Gpio> make_gpio(const BoardConfig& board, hal::Clock& clock) {
    return open_gpio(board, gpio_options(board, clock));
}

Devices make_devices(const BoardConfig& board, hal::Clock& clock, std::shared_ptr<hal::FrameGenerator> synthetic) {
    Devices d;
    d.camera = make_camera(board, clock, std::move(synthetic));
    hal::GpioOptions o = gpio_options(board, clock);
    if (board.text("gpio.backend") == "sim") {
        o.sim_timeline = std::make_shared<hal::SimTimeline>();
        d.camera = hal::announce_frames(std::move(d.camera), o.sim_timeline);
    }
    d.gpio = open_gpio(board, o);
    return d;
}

}  // namespace facecap::board
