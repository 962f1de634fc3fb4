// The libcamera camera: one capture stream, requests recycled when the consumer releases a frame.
#include <sys/mman.h>

#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <map>
#include <mutex>

#include <libcamera/camera_manager.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/logging.h>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/internal/backends.hpp"
#include "facecap/hal/internal/libcamera_compat.hpp"
#include "facecap/hal/pixel_convert.hpp"

namespace facecap::hal::internal {
namespace {

// libcamera allows one CameraManager per process: share it between cameras.
std::shared_ptr<libcamera::CameraManager> camera_manager() {
    static std::mutex mu;
    static std::weak_ptr<libcamera::CameraManager> shared;
    std::lock_guard lock(mu);
    if (auto cm = shared.lock()) return cm;
    if (!std::getenv("LIBCAMERA_LOG_LEVELS")) libcamera::logSetLevel("*", "ERROR");
    auto cm = std::shared_ptr<libcamera::CameraManager>(new libcamera::CameraManager,
                                                        [](libcamera::CameraManager* p) {
                                                            p->stop();
                                                            delete p;
                                                        });
    if (const int rc = cm->start(); rc != 0)
        throw CameraError("libcamera: cannot start the camera manager (error " + std::to_string(rc) + ")");
    shared = cm;
    return cm;
}

// Buffers, mappings and requests of one start()..stop(); frames keep it alive so their views stay valid.
struct Session {
    std::shared_ptr<libcamera::CameraManager> manager;
    std::shared_ptr<libcamera::Camera> camera;
    std::unique_ptr<libcamera::FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<libcamera::Request>> requests;
    std::map<const libcamera::FrameBuffer*, std::pair<void*, std::size_t>> mappings;  // whole dmabuf
    std::mutex mu;
    std::condition_variable cv;
    std::deque<libcamera::Request*> completed;
    bool running = false;
    bool disconnected = false;

    ~Session() {
        for (auto& [buffer, m] : mappings) munmap(m.first, m.second);
    }

    void on_complete(libcamera::Request* request) {
        if (request->status() == libcamera::Request::RequestCancelled) return;
        std::lock_guard lock(mu);
        completed.push_back(request);
        cv.notify_all();
    }
    void on_disconnect() {
        std::lock_guard lock(mu);
        disconnected = true;
        cv.notify_all();
    }
    void requeue(libcamera::Request* request) {
        std::lock_guard lock(mu);
        if (!running) return;
        lc::reuse_request(*request);
        camera->queueRequest(request);
    }
};

class LibcameraCamera final : public Camera {
  public:
    explicit LibcameraCamera(const CameraOptions& o) : manager_(camera_manager()) {
        const auto cameras = manager_->cameras();
        if (cameras.empty())
            throw CameraError(
                std::string("libcamera ") + libcamera::CameraManager::version() +
                ": no camera found (is the sensor connected and its overlay enabled? a Raspberry Pi 5 "
                "needs Raspberry Pi's libcamera build)");
        if (o.device.empty() || o.device == "0") {
            camera_ = cameras.front();
        } else if (o.device.find_first_not_of("0123456789") == std::string::npos) {
            const auto index = std::stoul(o.device);
            if (index >= cameras.size())
                throw CameraError("libcamera: camera index " + o.device + " out of range (" +
                                  std::to_string(cameras.size()) + " cameras)");
            camera_ = cameras[index];
        } else {
            camera_ = manager_->get(o.device);
            if (!camera_) {
                std::string ids;
                for (const auto& c : cameras) ids += (ids.empty() ? "" : ", ") + c->id();
                throw CameraError("libcamera: no camera with id '" + o.device + "' (present: " + ids + ")");
            }
        }
        if (camera_->acquire() != 0)
            throw CameraError("libcamera: camera " + camera_->id() + " is in use by another process");
        acquired_ = true;
    }

    ~LibcameraCamera() override {
        stop();
        if (acquired_) camera_->release();
    }

    std::string_view backend() const override { return "libcamera"; }
    std::string describe() const override { return "libcamera " + camera_->id(); }

    CameraConfig configure(const CameraConfig& wanted) override {
        const std::string name = "libcamera camera " + camera_->id();
        if (session_) throw CameraError(name + ": configure while started");
        auto config = lc::generate_capture_config(*camera_);
        if (!config || config->empty()) throw CameraError(name + ": no capture configuration");
        libcamera::StreamConfiguration& sc = config->at(0);
        std::vector<PixelFormat> offered;
        for (const auto& f : sc.formats().pixelformats())
            if (auto ours = lc::to_facecap(f)) offered.push_back(*ours);
        const PixelFormat chosen = choose_pixel_format(offered, wanted.pixel_format, name);
        sc.pixelFormat = lc::to_libcamera(chosen);
        if (wanted.width > 0 && wanted.height > 0)
            sc.size =
                libcamera::Size(static_cast<unsigned>(wanted.width), static_cast<unsigned>(wanted.height));
        sc.bufferCount = static_cast<unsigned>(std::max(2, wanted.buffer_count));
        const auto status = config->validate();
        if (status == libcamera::CameraConfiguration::Invalid)
            throw CameraError(name + ": configuration refused: " + sc.toString());
        if (sc.pixelFormat != lc::to_libcamera(chosen))
            throw CameraError(name + ": asked for " + std::string(pixel_format_name(chosen)) +
                              ", the camera gives " + sc.pixelFormat.toString());
        if ((wanted.width > 0 && sc.size.width != static_cast<unsigned>(wanted.width)) ||
            (wanted.height > 0 && sc.size.height != static_cast<unsigned>(wanted.height)))
            throw CameraError(name + ": " + std::to_string(wanted.width) + "x" +
                              std::to_string(wanted.height) + " is not available; the camera offers " +
                              sc.size.toString());
        if (camera_->configure(config.get()) != 0)
            throw CameraError(name + ": configure failed for " + sc.toString());
        CameraConfig c = wanted;
        c.width = static_cast<int>(sc.size.width);
        c.height = static_cast<int>(sc.size.height);
        c.pixel_format = chosen;
        c.buffer_count = static_cast<int>(sc.bufferCount);
        stride_ = sc.stride;
        stream_ = sc.stream();
        config_ = c;
        config_object_ = std::move(config);
        return c;
    }

    void start() override {
        if (session_) return;
        if (!stream_) configure(config_);
        const std::string name = "libcamera camera " + camera_->id();
        auto s = std::make_shared<Session>();
        s->manager = manager_;
        s->camera = camera_;
        s->allocator = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
        if (s->allocator->allocate(stream_) < 0) throw CameraError(name + ": cannot allocate buffers");
        for (const auto& buffer : s->allocator->buffers(stream_)) {
            // All planes of a buffer live in one dmabuf: map it once.
            const auto& planes = buffer->planes();
            std::size_t length = 0;
            for (const auto& p : planes) length = std::max<std::size_t>(length, p.offset + p.length);
            void* m = mmap(nullptr, length, PROT_READ, MAP_SHARED, lc::plane_fd(planes[0]), 0);
            if (m == MAP_FAILED) throw CameraError(name + ": cannot map a frame buffer");
            s->mappings[buffer.get()] = {m, length};
            auto request = camera_->createRequest();
            if (!request || request->addBuffer(stream_, buffer.get()) != 0)
                throw CameraError(name + ": cannot create a capture request");
            s->requests.push_back(std::move(request));
        }
        camera_->requestCompleted.connect(s.get(), &Session::on_complete);
        camera_->disconnected.connect(s.get(), &Session::on_disconnect);
        auto controls = lc::make_start_controls(*camera_);
        if (config_.fps > 0)
            lc::set_frame_duration(*camera_, controls,
                                   static_cast<std::int64_t>(std::llround(1e6 / config_.fps)));
        if (camera_->start(&controls) != 0) throw CameraError(name + ": start failed");
        s->running = true;
        for (auto& r : s->requests)
            if (camera_->queueRequest(r.get()) != 0) throw CameraError(name + ": cannot queue a request");
        session_ = s;
        have_sequence_ = false;
    }

    void stop() override {
        if (!session_) return;
        {
            std::lock_guard lock(session_->mu);
            session_->running = false;
        }
        camera_->stop();
        camera_->requestCompleted.disconnect(session_.get());
        camera_->disconnected.disconnect(session_.get());
        session_.reset();
    }

    CaptureStatus next(Frame& out, Nanos timeout_ns) override {
        if (!session_) return CaptureStatus::not_started;
        auto s = session_;
        libcamera::Request* request = nullptr;
        {
            std::unique_lock lock(s->mu);
            auto ready = [&] { return !s->completed.empty() || s->disconnected; };
            if (timeout_ns < 0)
                s->cv.wait(lock, ready);
            else if (!s->cv.wait_for(lock, std::chrono::nanoseconds(timeout_ns), ready))
                return CaptureStatus::timeout;
            if (s->disconnected) {
                last_error_ = "libcamera camera " + camera_->id() + " disconnected";
                return CaptureStatus::disconnected;
            }
            request = s->completed.front();
            s->completed.pop_front();
        }
        std::shared_ptr<void> hold(nullptr, [s, request](void*) { s->requeue(request); });
        const libcamera::FrameBuffer* buffer = request->findBuffer(stream_);
        const auto& meta = buffer->metadata();
        if (meta.status != libcamera::FrameMetadata::FrameSuccess) {
            last_error_ =
                "libcamera camera " + camera_->id() + ": frame " + std::to_string(meta.sequence) + " failed";
            ++stats_.errors;
            return CaptureStatus::error;
        }
        const auto& mapping = s->mappings.at(buffer);
        const auto& plane = buffer->planes()[0];
        RawBuffer raw;
        raw.format = config_.pixel_format;
        raw.data = static_cast<const std::uint8_t*>(mapping.first) + plane.offset;
        raw.bytes = meta.planes().empty() ? plane.length : meta.planes()[0].bytesused;
        raw.width = config_.width;
        raw.height = config_.height;
        raw.stride = stride_;
        cv::Mat luma;
        bool view = false;
        std::string error;
        if (!is_zero_copy(raw.format)) {
            if (scratch_.u && scratch_.u->refcount > 1) scratch_ = cv::Mat();
            if (!raw_to_luma(raw, jpeg_, describe(), scratch_, view, error)) {
                last_error_ = error;
                ++stats_.errors;
                return CaptureStatus::error;
            }
            luma = scratch_;
            hold.reset();
        } else if (!raw_to_luma(raw, jpeg_, describe(), luma, view, error)) {
            last_error_ = error;
            ++stats_.errors;
            return CaptureStatus::error;
        }
        const Nanos mono =
            lc::sensor_timestamp(request->metadata()).value_or(static_cast<std::int64_t>(meta.timestamp));
        std::uint32_t dropped = 0;
        if (have_sequence_ && meta.sequence > last_sequence_ + 1)
            dropped = meta.sequence - last_sequence_ - 1;
        last_sequence_ = meta.sequence;
        have_sequence_ = true;
        out.luma = luma;
        out.monotonic_ns = mono;
        out.realtime_ns = mono + (system_.realtime_ns() - system_.monotonic_ns());
        out.sequence = meta.sequence;
        out.dropped_before = dropped;
        out.source = camera_->id();
        out.buffer = std::move(hold);
        ++stats_.delivered;
        stats_.dropped += dropped;
        return CaptureStatus::ok;
    }

  private:
    std::shared_ptr<libcamera::CameraManager> manager_;
    std::shared_ptr<libcamera::Camera> camera_;
    bool acquired_ = false;
    std::unique_ptr<libcamera::CameraConfiguration> config_object_;
    libcamera::Stream* stream_ = nullptr;
    unsigned stride_ = 0;
    std::shared_ptr<Session> session_;
    bool have_sequence_ = false;
    unsigned last_sequence_ = 0;
    JpegDecoder jpeg_;
    cv::Mat scratch_;
    SystemClock system_;
};

}  // namespace

std::unique_ptr<Camera> make_libcamera_camera(const CameraOptions& options) {
    return std::make_unique<LibcameraCamera>(options);
}

}  // namespace facecap::hal::internal
