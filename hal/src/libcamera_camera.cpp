// The libcamera camera: one capture stream, requests recycled when the consumer releases a frame.
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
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
#include "facecap/hal/internal/libcamera_backend.hpp"
#include "facecap/hal/internal/libcamera_compat.hpp"
#include "facecap/hal/pixel_convert.hpp"

namespace facecap::hal::internal {

// libcamera allows one CameraManager per process: share it between cameras.
std::shared_ptr<libcamera::CameraManager> libcamera_manager() {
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

namespace {

// Buffers, mappings and requests of one start()..stop(); frames keep it alive so their views stay valid.
struct Session {
    std::shared_ptr<libcamera::CameraManager> manager;
    std::shared_ptr<libcamera::Camera> camera;
    std::unique_ptr<libcamera::FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<libcamera::FrameBuffer>> own_buffers;  // memfd, where the allocator cannot
    std::vector<std::unique_ptr<libcamera::Request>> requests;
    std::map<const libcamera::FrameBuffer*, std::pair<void*, std::size_t>> mappings;  // whole dmabuf
    std::mutex mu;
    std::condition_variable cv;
    std::deque<libcamera::Request*> completed;
    // Paced (interval > 0): released requests wait here until next() queues them, one per interval.
    std::deque<libcamera::Request*> parked;
    std::chrono::steady_clock::duration interval{0};
    std::chrono::steady_clock::time_point next_queue{};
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
        if (interval.count() > 0) {
            parked.push_back(request);
            cv.notify_all();
            return;
        }
        queue(request);
    }
    void queue(libcamera::Request* request) {
        lc::reuse_request(*request);
        lc::prepare_buffers(*request);
        camera->queueRequest(request);
    }
    // Paced: queues the parked requests whose time has come (mu held); the time the next one is due.
    std::chrono::steady_clock::time_point queue_due() {
        const auto now = std::chrono::steady_clock::now();
        while (!parked.empty() && now >= next_queue) {
            queue(parked.front());
            parked.pop_front();
            // Steady at `interval`, without a burst to catch up after the consumer held its frames.
            next_queue = std::max(next_queue + interval, now - interval);
        }
        return parked.empty() ? std::chrono::steady_clock::time_point::max() : next_queue;
    }
};

class LibcameraCamera final : public Camera {
  public:
    explicit LibcameraCamera(const CameraOptions& o)
        : manager_(libcamera_manager()), frame_step_(std::max<std::uint32_t>(1, o.frame_step)),
          max_frames_(o.max_frames), request_rate_hz_(o.request_rate_hz) {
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
        const CameraControls& k = wanted.controls;
        lc::set_flips(*config, k.hflip, k.vflip, k.rotation);
        if (k.sensor_mode && !lc::set_sensor_mode(*config, *k.sensor_mode))
            throw CameraError(name + ": camera.sensor_mode needs libcamera 0.2 or newer (this is " +
                              libcamera::CameraManager::version() + ")");
        const auto status = config->validate();
        if (status == libcamera::CameraConfiguration::Invalid)
            throw CameraError(name + ": configuration refused: " + sc.toString());
        check_adjusted(*config, wanted, chosen, name);
        if (camera_->configure(config.get()) != 0)
            throw CameraError(name + ": configure failed for " + sc.toString());
        CameraConfig c = wanted;
        c.width = static_cast<int>(sc.size.width);
        c.height = static_cast<int>(sc.size.height);
        c.pixel_format = chosen;
        c.buffer_count = static_cast<int>(sc.bufferCount);
        stride_ = sc.stride;
        frame_size_ = sc.frameSize;
        stream_ = sc.stream();
        config_ = c;
        config_object_ = std::move(config);
        return c;
    }

    void start() override {
        if (session_) return;
        if (!stream_) configure(config_);
        const std::string name = "libcamera camera " + camera_->id();
        auto controls = start_controls(name);  // refused controls throw before anything is allocated
        auto s = std::make_shared<Session>();
        s->manager = manager_;
        s->camera = camera_;
        if (request_rate_hz_ > 0)
            s->interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(1.0 / request_rate_hz_));
        s->next_queue = std::chrono::steady_clock::now();
        allocate_buffers(*s, name);
        camera_->requestCompleted.connect(s.get(), &Session::on_complete);
        camera_->disconnected.connect(s.get(), &Session::on_disconnect);
        if (camera_->start(&controls) != 0) {
            camera_->requestCompleted.disconnect(s.get());
            camera_->disconnected.disconnect(s.get());
            throw CameraError(name + ": start failed");
        }
        s->running = true;
        session_ = s;
        for (auto& r : s->requests)
            if (lc::prepare_buffers(*r), camera_->queueRequest(r.get()) != 0) {
                stop();
                throw CameraError(name + ": cannot queue a request");
            }
        have_sequence_ = false;
        own_numbering_ = false;
        counted_ = 0;
        kept_ = 0;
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
        if (max_frames_ > 0 && kept_ >= max_frames_) return CaptureStatus::end_of_stream;
        auto s = session_;
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
        for (;;) {
            libcamera::Request* request = nullptr;
            if (const auto st = wait_request(*s, timeout_ns, deadline, request); st != CaptureStatus::ok)
                return st;
            std::shared_ptr<void> hold(nullptr, [s, request](void*) { s->requeue(request); });
            const libcamera::FrameBuffer* buffer = request->findBuffer(stream_);
            const auto& meta = buffer->metadata();
            if (meta.status != libcamera::FrameMetadata::FrameSuccess) {
                last_error_ = "libcamera camera " + camera_->id() + ": frame " + std::to_string(meta.sequence) +
                              " failed (status " + std::to_string(static_cast<int>(meta.status)) + ")";
                ++stats_.errors;
                return CaptureStatus::error;
            }
            const std::uint64_t seq = sequence_of(meta);
            if (seq % frame_step_ != 0) continue;  // `hold` gives the request straight back
            return deliver(*s, *request, *buffer, seq / frame_step_, std::move(hold), out);
        }
    }

  private:
    // A stream configuration validate() changed from what the board asked for is an error naming both.
    void check_adjusted(const libcamera::CameraConfiguration& config, const CameraConfig& wanted,
                        PixelFormat chosen, const std::string& name) const {
        const libcamera::StreamConfiguration& sc = config.at(0);
        if (sc.pixelFormat != lc::to_libcamera(chosen))
            throw CameraError(name + ": asked for " + std::string(pixel_format_name(chosen)) +
                              ", the camera gives " + sc.pixelFormat.toString());
        if ((wanted.width > 0 && sc.size.width != static_cast<unsigned>(wanted.width)) ||
            (wanted.height > 0 && sc.size.height != static_cast<unsigned>(wanted.height)))
            throw CameraError(name + ": " + std::to_string(wanted.width) + "x" +
                              std::to_string(wanted.height) + " is not available; the camera offers " +
                              sc.size.toString());
        const CameraControls& k = wanted.controls;
        if (!lc::flips_kept(config, k.hflip, k.vflip, k.rotation))
            throw CameraError(name + ": cannot flip or rotate the image as asked (camera.hflip/vflip/rotation)");
    }

    // Exposure, gain, AE and frame-duration limits as start controls. A control the board sets and the
    // camera does not have is an error naming both; the limits derived from camera.fps are only applied
    // where the camera has them (libcamera's virtual camera has none).
    libcamera::ControlList start_controls(const std::string& name) const {
        const CameraControls& k = config_.controls;
        auto controls = lc::make_start_controls(*camera_);
        auto need = [&](bool ok, const char* key, const char* control) {
            if (!ok) throw CameraError(name + ": " + key + ": the camera has no " + control + " control");
        };
        namespace c = libcamera::controls;
        if (!k.auto_exposure)
            need(lc::set_auto_exposure(*camera_, controls, false), "camera.auto_exposure", "AeEnable");
        if (k.exposure_us) {
            need(lc::has_control(*camera_, c::ExposureTime), "camera.exposure_us", "ExposureTime");
            controls.set(c::ExposureTime, static_cast<std::int32_t>(*k.exposure_us));
        }
        if (k.analogue_gain) {
            need(lc::has_control(*camera_, c::AnalogueGain), "camera.analogue_gain", "AnalogueGain");
            controls.set(c::AnalogueGain, static_cast<float>(*k.analogue_gain));
        }
        const std::int64_t from_fps = config_.fps > 0 ? std::llround(1e6 / config_.fps) : 0;
        const std::int64_t lo = k.frame_duration_min_us.value_or(from_fps);
        const std::int64_t hi = k.frame_duration_max_us.value_or(std::max(lo, from_fps));
        const bool explicit_limits = k.frame_duration_min_us || k.frame_duration_max_us;
        if (lo > 0 && !lc::set_frame_duration_limits(*camera_, controls, lo, hi) && explicit_limits)
            need(false, "camera.frame_duration_us", "FrameDurationLimits");
        return controls;
    }

    // FrameBufferAllocator's buffers, or where the pipeline cannot export any (no dma-heap, as for the
    // virtual camera in a container) buffers of our own in memfds. Maps each buffer once, makes its request.
    void allocate_buffers(Session& s, const std::string& name) {
        std::vector<libcamera::FrameBuffer*> buffers;
        s.allocator = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
        if (s.allocator->allocate(stream_) > 0) {
            for (const auto& b : s.allocator->buffers(stream_)) buffers.push_back(b.get());
        } else {
            s.allocator.reset();
            for (int i = 0; i < config_.buffer_count; ++i) {
                s.own_buffers.push_back(memfd_buffer(name));
                buffers.push_back(s.own_buffers.back().get());
            }
        }
        for (libcamera::FrameBuffer* buffer : buffers) {
            // All planes of a buffer live in one dmabuf/memfd: map it once.
            const auto& planes = buffer->planes();
            std::size_t length = 0;
            for (const auto& p : planes) length = std::max<std::size_t>(length, p.offset + p.length);
            void* m = mmap(nullptr, length, PROT_READ, MAP_SHARED, lc::plane_fd(planes[0]), 0);
            if (m == MAP_FAILED) throw CameraError(name + ": cannot map a frame buffer");
            s.mappings[buffer] = {m, length};
            auto request = camera_->createRequest();
            if (!request || request->addBuffer(stream_, buffer) != 0)
                throw CameraError(name + ": cannot create a capture request");
            s.requests.push_back(std::move(request));
        }
    }

    // One frame buffer in a memfd, its planes laid out as the pixel format has them.
    std::unique_ptr<libcamera::FrameBuffer> memfd_buffer(const std::string& name) const {
        const unsigned h = static_cast<unsigned>(config_.height);
        std::vector<unsigned> sizes;
        switch (config_.pixel_format) {
            case PixelFormat::nv12:
                sizes = {stride_ * h, stride_ * ((h + 1) / 2)};
                break;
            case PixelFormat::yuv420:
                sizes = {stride_ * h, (stride_ / 2) * ((h + 1) / 2), (stride_ / 2) * ((h + 1) / 2)};
                break;
            default:
                sizes = {frame_size_ > 0 ? frame_size_ : stride_ * h};
        }
        std::size_t total = 0;
        for (unsigned n : sizes) total += n;
        const int fd = ::memfd_create("facecap-frame", MFD_CLOEXEC);
        if (fd < 0 || ::ftruncate(fd, static_cast<off_t>(total)) != 0) {
            const std::string why = std::strerror(errno);
            if (fd >= 0) ::close(fd);
            throw CameraError(name + ": no frame buffers (the pipeline exports none; memfd: " + why + ")");
        }
        const libcamera::SharedFD shared(fd);  // duplicates
        ::close(fd);
        std::vector<libcamera::FrameBuffer::Plane> planes;
        unsigned offset = 0;
        for (unsigned n : sizes) {
            libcamera::FrameBuffer::Plane p;
            p.fd = shared;
            p.offset = offset;
            p.length = n;
            planes.push_back(p);
            offset += n;
        }
        return std::make_unique<libcamera::FrameBuffer>(planes);
    }

    // Waits for the next completed request (or the camera's disconnection) until the deadline.
    CaptureStatus wait_request(Session& s, Nanos timeout_ns, std::chrono::steady_clock::time_point deadline,
                               libcamera::Request*& request) {
        std::unique_lock lock(s.mu);
        auto ready = [&] { return !s.completed.empty() || s.disconnected; };
        for (;;) {
            const auto due = s.queue_due();  // paced: requests are queued from here
            if (ready()) break;
            const std::size_t parked = s.parked.size();
            auto woken = [&] { return ready() || s.parked.size() != parked; };
            const auto until = timeout_ns < 0 ? due : std::min(due, deadline);
            if (until == std::chrono::steady_clock::time_point::max())
                s.cv.wait(lock, woken);
            else
                s.cv.wait_until(lock, until, woken);
            if (ready()) break;
            if (timeout_ns >= 0 && std::chrono::steady_clock::now() >= deadline) return CaptureStatus::timeout;
        }
        if (s.disconnected) {
            last_error_ = "libcamera camera " + camera_->id() + " disconnected (unplugged, or its pipeline "
                          "went away)";
            return CaptureStatus::disconnected;
        }
        request = s.completed.front();
        s.completed.pop_front();
        return CaptureStatus::ok;
    }

    // The frame's number since start(): the pipeline's sequence, or where the pipeline leaves it at 0 (the
    // virtual camera of libcamera 0.4) our own count. Counts frames the pipeline skipped as dropped.
    std::uint64_t sequence_of(const libcamera::FrameMetadata& meta) {
        if (have_sequence_ && !own_numbering_ && meta.sequence <= last_sequence_) own_numbering_ = true;
        std::uint64_t seq = own_numbering_ ? counted_ : meta.sequence;
        if (!own_numbering_ && have_sequence_ && meta.sequence > last_sequence_ + 1) {
            const std::uint32_t lost = meta.sequence - last_sequence_ - 1;
            pending_dropped_ += lost / frame_step_;
        }
        last_sequence_ = meta.sequence;
        have_sequence_ = true;
        ++counted_;
        return seq;
    }

    CaptureStatus deliver(Session& s, libcamera::Request& request, const libcamera::FrameBuffer& buffer,
                          std::uint64_t seq, std::shared_ptr<void> hold, Frame& out) {
        const auto& meta = buffer.metadata();
        const auto& mapping = s.mappings.at(&buffer);
        const auto& plane = buffer.planes()[0];
        RawBuffer raw;
        raw.format = config_.pixel_format;
        raw.data = static_cast<const std::uint8_t*>(mapping.first) + plane.offset;
        // A pipeline that does not fill bytesused (the virtual camera of 0.4) delivers whole planes.
        const unsigned used = meta.planes().empty() ? 0 : meta.planes()[0].bytesused;
        raw.bytes = used > 0 ? used : plane.length;
        raw.width = config_.width;
        raw.height = config_.height;
        raw.stride = stride_;
        cv::Mat luma;
        bool view = false;
        std::string error;
        cv::Mat& target = is_zero_copy(raw.format) ? luma : scratch_;
        if (!is_zero_copy(raw.format) && scratch_.u && scratch_.u->refcount > 1) scratch_ = cv::Mat();
        if (!raw_to_luma(raw, jpeg_, describe(), target, view, error)) {
            last_error_ = error;
            ++stats_.errors;
            return CaptureStatus::error;
        }
        if (!is_zero_copy(raw.format)) {
            luma = scratch_;
            hold.reset();
        }
        const std::int64_t stamp = meta.timestamp > 0 ? static_cast<std::int64_t>(meta.timestamp) : 0;
        const Nanos mono = lc::sensor_timestamp(request.metadata()).value_or(stamp);
        out.luma = luma;
        out.monotonic_ns = mono;
        out.realtime_ns = mono + (system_.realtime_ns() - system_.monotonic_ns());
        out.sequence = seq;
        out.dropped_before = static_cast<std::uint32_t>(pending_dropped_);
        out.source = camera_->id();
        out.buffer = std::move(hold);
        ++stats_.delivered;
        stats_.dropped += pending_dropped_;
        pending_dropped_ = 0;
        ++kept_;
        return CaptureStatus::ok;
    }

    std::shared_ptr<libcamera::CameraManager> manager_;
    std::shared_ptr<libcamera::Camera> camera_;
    const std::uint32_t frame_step_;
    const std::uint64_t max_frames_;
    const double request_rate_hz_;
    bool acquired_ = false;
    std::unique_ptr<libcamera::CameraConfiguration> config_object_;
    libcamera::Stream* stream_ = nullptr;
    unsigned stride_ = 0;
    unsigned frame_size_ = 0;
    std::shared_ptr<Session> session_;
    bool have_sequence_ = false;
    bool own_numbering_ = false;
    unsigned last_sequence_ = 0;
    std::uint64_t counted_ = 0;
    std::uint64_t kept_ = 0;
    std::uint64_t pending_dropped_ = 0;
    JpegDecoder jpeg_;
    cv::Mat scratch_;
    SystemClock system_;
};

}  // namespace


std::unique_ptr<Camera> make_libcamera_camera(const CameraOptions& options) {
    return std::make_unique<LibcameraCamera>(options);
}

namespace {
// "FORMAT WxH" for each format and size a stream role offers (a size range where the camera scales).
void add_modes(libcamera::Camera& camera, libcamera::StreamRole role, const char* what,
               std::vector<std::string>& modes) {
    auto config = camera.generateConfiguration({role});
    if (!config || config->empty()) return;
    const libcamera::StreamFormats& formats = config->at(0).formats();
    for (const auto& f : formats.pixelformats()) {
        std::string line(what);
        line.append(" ").append(f.toString()).append(":");
        const auto sizes = formats.sizes(f);
        if (!sizes.empty()) {
            for (const auto& s : sizes) line.append(" ").append(s.toString());
        } else {
            line.append(" ").append(formats.range(f).toString());
        }
        modes.push_back(line);
    }
}
}  // namespace

std::vector<CameraInfo> list_libcamera_cameras() {
    auto manager = libcamera_manager();
    std::vector<CameraInfo> out;
    for (const auto& camera : manager->cameras()) {
        CameraInfo info;
        info.backend = "libcamera";
        info.id = camera->id();
        info.model = lc::camera_model(*camera);
        add_modes(*camera, libcamera::StreamRole::Raw, "sensor", info.modes);
        add_modes(*camera, libcamera::StreamRole::VideoRecording, "stream", info.modes);
        out.push_back(std::move(info));
    }
    return out;
}

}  // namespace facecap::hal::internal
