// The sim camera: frames from an image directory, a Y4M file or a FrameGenerator, paced by a Clock.
#include <cmath>
#include <cstdio>
#include <fstream>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/hal/internal/backends.hpp"

namespace facecap::hal::internal {
namespace {

bool looks_like_y4m(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    char magic[9] = {};
    f.read(magic, 9);
    return f.gcount() == 9 && std::string(magic, 9) == "YUV4MPEG2";
}

std::string indexed(const std::string& stem, std::uint64_t i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "_%05llu", static_cast<unsigned long long>(i));
    return stem + buf;
}

// A Mat the camera may overwrite: the previous one unless a consumer still holds it.
void reusable(cv::Mat& m) {
    if (m.u && m.u->refcount > 1) m = cv::Mat();
}

class SimCamera final : public Camera {
  public:
    explicit SimCamera(const CameraOptions& o) : options_(o), clock_(o.clock) {
        if (!clock_) throw CameraError("sim camera: no Clock given");
        if (o.generator) {
            kind_ = Kind::generator;
            name_ = "synthetic";
            return;
        }
        const std::filesystem::path path = o.device;
        name_ = path.string();
        if (o.device.empty())
            throw CameraError(
                "sim camera: no source (camera.sim.path is empty and no synthetic source given)");
        std::error_code ec;
        if (!std::filesystem::exists(path, ec))
            throw CameraError("sim camera: " + name_ + ": no such file or directory");
        try {
            if (std::filesystem::is_directory(path, ec)) {
                files_ = list_image_files(path);
                if (files_.empty())
                    throw CameraError("sim camera: " + name_ +
                                      ": no .jpg/.jpeg/.pgm/.ppm frames in the directory");
                kind_ = Kind::files;
            } else if (path.extension() == ".y4m" || looks_like_y4m(path)) {
                y4m_ = std::make_unique<Y4mReader>(path);
                kind_ = Kind::y4m;
                check_first_y4m_frame();
            } else {
                files_ = {path};
                kind_ = Kind::files;
            }
        } catch (const ImageError& e) {
            throw CameraError(std::string("sim camera: ") + e.what());
        }
    }

    std::string_view backend() const override { return "sim"; }
    std::string describe() const override { return "sim " + name_; }

    CameraConfig configure(const CameraConfig& wanted) override {
        if (started_) throw CameraError("sim camera " + name_ + ": configure while started");
        if (wanted.pixel_format != PixelFormat::automatic && wanted.pixel_format != PixelFormat::grey)
            throw CameraError("sim camera " + name_ + ": delivers grey frames only; pixel format '" +
                              std::string(pixel_format_name(wanted.pixel_format)) + "' is not available");
        if (wanted.buffer_count < 1)
            throw CameraError("sim camera " + name_ + ": buffer count " +
                              std::to_string(wanted.buffer_count) + " < 1");
        cv::Size native;
        double native_fps = 0;
        try {
            if (kind_ == Kind::files) {
                native = read_luma(files_.front()).size();
            } else if (kind_ == Kind::y4m) {
                native = {y4m_->header().width, y4m_->header().height};
                native_fps = y4m_->header().fps();
            } else {
                native = {wanted.width, wanted.height};
                if (native.width <= 0 || native.height <= 0)
                    throw CameraError("sim camera synthetic: width and height must be set");
            }
        } catch (const ImageError& e) {
            throw CameraError(std::string("sim camera: ") + e.what());
        }
        if ((wanted.width && wanted.width != native.width) ||
            (wanted.height && wanted.height != native.height))
            throw CameraError("sim camera " + name_ + ": frames are " + std::to_string(native.width) + "x" +
                              std::to_string(native.height) + ", configured " + std::to_string(wanted.width) +
                              "x" + std::to_string(wanted.height));
        CameraConfig c = wanted;
        c.width = native.width;
        c.height = native.height;
        c.pixel_format = PixelFormat::grey;
        if (c.fps <= 0) c.fps = native_fps;
        if (!(c.fps > 0) || !std::isfinite(c.fps))
            throw CameraError("sim camera " + name_ + ": the frame rate must be set (camera.fps > 0)");
        if (kind_ == Kind::generator) options_.generator->configure(native);
        config_ = c;
        configured_ = true;
        return c;
    }

    void start() override {
        if (started_) return;
        if (!configured_) configure(config_);
        t0_ = clock_->monotonic_ns();
        realtime_offset_ = clock_->realtime_ns() - t0_;
        next_index_ = 0;
        end_ = false;
        if (y4m_) {
            y4m_->rewind();
            y4m_pos_ = 0;
        }
        started_ = true;
    }

    void stop() override { started_ = false; }

    CaptureStatus next(Frame& out, Nanos timeout_ns) override {
        if (!started_) return CaptureStatus::not_started;
        if (end_) return CaptureStatus::end_of_stream;
        std::uint64_t n = next_index_;
        if (options_.pacing == SimPacing::clock) {
            const Nanos now = clock_->monotonic_ns();
            // Frames keep coming while the consumer is away: all but the newest buffer_count are lost.
            const std::uint64_t latest = latest_index(now);
            const std::uint64_t keep = static_cast<std::uint64_t>(config_.buffer_count);
            if (latest + 1 > n + keep) n = latest + 1 - keep;
            const Nanos due = frame_time(n);
            if (timeout_ns >= 0 && due > now + timeout_ns) {
                clock_->sleep_until(now + timeout_ns);
                return CaptureStatus::timeout;
            }
        }
        cv::Mat luma;
        std::string source;
        const CaptureStatus st = produce(n, luma, source);
        if (st == CaptureStatus::end_of_stream) {
            end_ = true;
            return st;
        }
        const std::uint64_t dropped = n - next_index_;
        next_index_ = n + 1;
        stats_.dropped += dropped;
        // An unreadable frame keeps its slot in time like any other (a virtual clock moves on), so the
        // consumer can record it as lost.
        const Nanos t = frame_time(n);
        if (options_.pacing == SimPacing::clock) clock_->sleep_until(t);
        out.monotonic_ns = t;
        out.realtime_ns = t + realtime_offset_;
        out.sequence = n;
        out.dropped_before = static_cast<std::uint32_t>(dropped);
        out.source = std::move(source);
        out.buffer.reset();
        out.unreadable = st != CaptureStatus::ok;
        if (out.unreadable) {
            out.luma.release();
            ++stats_.errors;
            return st;
        }
        out.luma = luma;
        ++stats_.delivered;
        return CaptureStatus::ok;
    }

  private:
    enum class Kind { files, y4m, generator };

    Nanos frame_time(std::uint64_t n) const {
        return t0_ + static_cast<Nanos>(std::llround(static_cast<double>(n) * 1e9 / config_.fps));
    }

    // The newest frame index whose time has come (0 before the start).
    std::uint64_t latest_index(Nanos now) const {
        if (now <= t0_) return 0;
        auto k = static_cast<std::uint64_t>(static_cast<double>(now - t0_) * config_.fps / 1e9);
        while (frame_time(k + 1) <= now) ++k;
        while (k > 0 && frame_time(k) > now) --k;
        return k;
    }

    CaptureStatus produce(std::uint64_t n, cv::Mat& luma, std::string& source) {
        try {
            switch (kind_) {
                case Kind::files: {
                    if (!options_.loop && n >= files_.size()) return CaptureStatus::end_of_stream;
                    const auto& file = files_[n % files_.size()];
                    source = file.stem().string();
                    luma = read_luma(file);
                    if (luma.cols != config_.width || luma.rows != config_.height) {
                        last_error_ = "sim camera: " + file.string() + ": frame is " +
                                      std::to_string(luma.cols) + "x" + std::to_string(luma.rows) +
                                      ", stream is " + std::to_string(config_.width) + "x" +
                                      std::to_string(config_.height);
                        return CaptureStatus::error;
                    }
                    return CaptureStatus::ok;
                }
                case Kind::y4m:
                    return produce_y4m(n, luma, source);
                case Kind::generator: {
                    source = indexed("synthetic", n);
                    reusable(scratch_);
                    if (scratch_.rows != config_.height || scratch_.cols != config_.width)
                        scratch_.create(config_.height, config_.width, CV_8UC1);
                    if (!options_.generator->generate(n, scratch_)) return CaptureStatus::end_of_stream;
                    if (scratch_.rows != config_.height || scratch_.cols != config_.width ||
                        scratch_.type() != CV_8UC1) {
                        last_error_ = "sim camera: the frame generator changed the frame size or type";
                        return CaptureStatus::error;
                    }
                    luma = scratch_;
                    return CaptureStatus::ok;
                }
            }
        } catch (const ImageError& e) {
            last_error_ = std::string("sim camera: ") + e.what();
            return CaptureStatus::error;
        } catch (const std::exception& e) {
            last_error_ = std::string("sim camera ") + name_ + ": " + e.what();
            return CaptureStatus::error;
        }
        return CaptureStatus::error;
    }

    // A Y4M stream must start with a readable frame: a file without one (no FRAME marker, a bad one, only a
    // header or a cut first frame) is refused at open, naming the file, instead of playing nothing.
    void check_first_y4m_frame() {
        cv::Mat first;
        if (!y4m_->read(first))
            throw ImageError(name_, y4m_->cut().empty()
                                        ? "Y4M stream has no frame (no FRAME marker after the header)"
                                        : "Y4M stream has no complete frame: " + y4m_->cut());
        y4m_->rewind();
    }

    CaptureStatus produce_y4m(std::uint64_t n, cv::Mat& luma, std::string& source) {
        const std::string stem = std::filesystem::path(name_).stem().string();
        for (;;) {
            std::uint64_t target = n;
            if (y4m_count_) {
                if (!options_.loop && n >= *y4m_count_) return CaptureStatus::end_of_stream;
                target = n % *y4m_count_;
            }
            source = indexed(stem, target);
            if (target < y4m_pos_) {
                y4m_->rewind();
                y4m_pos_ = 0;
            }
            bool eof = false;
            while (y4m_pos_ < target && !eof) {
                if (read_y4m_frame(skip_))
                    ++y4m_pos_;
                else
                    eof = true;
            }
            reusable(scratch_);
            if (!eof && read_y4m_frame(scratch_)) {
                ++y4m_pos_;
                luma = scratch_;
                return CaptureStatus::ok;
            }
            // Now the length is known; an empty file or a non-looping stream ends here.
            y4m_count_ = y4m_pos_;
            if (*y4m_count_ == 0 || !options_.loop) return CaptureStatus::end_of_stream;
        }
    }

    // The next Y4M frame. A bad FRAME marker is an unreadable frame that ends the readable stream: what
    // follows cannot be found (the length becomes the frames before it, so a loop replays those and a
    // stream without any frame ends instead of failing on every later call).
    bool read_y4m_frame(cv::Mat& luma) {
        try {
            return y4m_->read(luma);
        } catch (const ImageError&) {
            y4m_count_ = y4m_pos_;
            throw;
        }
    }

    CameraOptions options_;
    Clock* clock_;
    Kind kind_ = Kind::files;
    std::string name_;
    std::vector<std::filesystem::path> files_;
    std::unique_ptr<Y4mReader> y4m_;
    std::uint64_t y4m_pos_ = 0;
    std::optional<std::uint64_t> y4m_count_;
    cv::Mat scratch_, skip_;
    bool configured_ = false;
    bool started_ = false;
    bool end_ = false;
    Nanos t0_ = 0;
    Nanos realtime_offset_ = 0;
    std::uint64_t next_index_ = 0;
};

}  // namespace

std::unique_ptr<Camera> make_sim_camera(const CameraOptions& options) {
    return std::make_unique<SimCamera>(options);
}

}  // namespace facecap::hal::internal
