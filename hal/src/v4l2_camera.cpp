// The v4l2 camera: V4L2 mmap streaming for UVC and mono CSI cameras, luma views where the format allows.
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/internal/backends.hpp"
#include "facecap/hal/internal/v4l2_controls.hpp"
#include "facecap/hal/pixel_convert.hpp"
#include "facecap/hal/v4l2_formats.hpp"

namespace facecap::hal {

std::string fourcc_to_string(std::uint32_t fourcc) {
    std::string s(4, '?');
    for (int i = 0; i < 4; ++i) {
        const char c = static_cast<char>((fourcc >> (8 * i)) & 0xFF);
        if (c >= 32 && c < 127) s[i] = c;
    }
    return s;
}

std::optional<PixelFormat> pixel_format_from_v4l2(std::uint32_t fourcc) {
    switch (fourcc) {
        case V4L2_PIX_FMT_GREY:
            return PixelFormat::grey;
        case V4L2_PIX_FMT_Y10:
            return PixelFormat::y10;
        case V4L2_PIX_FMT_Y10P:
            return PixelFormat::y10p;
        case V4L2_PIX_FMT_YUYV:
            return PixelFormat::yuyv;
        case V4L2_PIX_FMT_NV12:
            return PixelFormat::nv12;
        case V4L2_PIX_FMT_YUV420:
            return PixelFormat::yuv420;
        case V4L2_PIX_FMT_MJPEG:
        case V4L2_PIX_FMT_JPEG:
            return PixelFormat::mjpeg;
        default:
            return std::nullopt;
    }
}

std::uint32_t v4l2_fourcc_for(PixelFormat f) {
    switch (f) {
        case PixelFormat::grey:
            return V4L2_PIX_FMT_GREY;
        case PixelFormat::y10:
            return V4L2_PIX_FMT_Y10;
        case PixelFormat::y10p:
            return V4L2_PIX_FMT_Y10P;
        case PixelFormat::yuyv:
            return V4L2_PIX_FMT_YUYV;
        case PixelFormat::nv12:
            return V4L2_PIX_FMT_NV12;
        case PixelFormat::yuv420:
            return V4L2_PIX_FMT_YUV420;
        case PixelFormat::mjpeg:
            return V4L2_PIX_FMT_MJPEG;
        case PixelFormat::automatic:
            break;
    }
    return 0;
}

namespace internal {
namespace {

int xioctl(int fd, unsigned long request, void* arg) {
    int r = 0;
    do {
        r = ioctl(fd, request, arg);
    } while (r == -1 && errno == EINTR);
    return r;
}

std::string errno_text() {
    return std::strerror(errno);
}

// The open device node; closed when the camera and every outstanding frame are gone.
struct Device {
    int fd = -1;
    std::string path;
    ~Device() {
        if (fd >= 0) ::close(fd);
    }
};

// Mapped capture buffers of one streaming session. Frames hold a reference so their views stay valid
// after stop(); a released frame's buffer is queued again while the session is still streaming.
struct Session {
    std::shared_ptr<Device> device;
    struct Mapping {
        void* start = MAP_FAILED;
        std::size_t length = 0;
    };
    std::vector<Mapping> buffers;
    std::mutex mu;
    bool streaming = false;

    ~Session() {
        // The driver frees the buffers at the next VIDIOC_REQBUFS or when the device is closed.
        for (auto& b : buffers)
            if (b.start != MAP_FAILED) munmap(b.start, b.length);
    }

    void requeue(std::uint32_t index) {
        std::lock_guard lock(mu);
        if (!streaming) return;
        v4l2_buffer buf{};
        buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        buf.memory = V4L2_MEMORY_MMAP;
        buf.index = index;
        xioctl(device->fd, VIDIOC_QBUF, &buf);
    }
};

class V4l2Camera final : public Camera {
  public:
    explicit V4l2Camera(const CameraOptions& o) : device_(std::make_shared<Device>()) {
        device_->path = o.device.empty() ? "/dev/video0" : o.device;
        const std::string& path = device_->path;
        device_->fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (device_->fd < 0) throw CameraError("v4l2 camera " + path + ": cannot open: " + errno_text());
        v4l2_capability cap{};
        if (xioctl(device_->fd, VIDIOC_QUERYCAP, &cap) != 0)
            throw CameraError("v4l2 camera " + path +
                              ": not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text() + ")");
        const std::uint32_t caps =
            (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
        if (!(caps & V4L2_CAP_VIDEO_CAPTURE))
            throw CameraError("v4l2 camera " + path + ": " + reinterpret_cast<const char*>(cap.card) +
                              " is not a single-planar video capture device");
        if (!(caps & V4L2_CAP_STREAMING))
            throw CameraError("v4l2 camera " + path + ": the device does not support streaming I/O");
        card_ = reinterpret_cast<const char*>(cap.card);
    }

    ~V4l2Camera() override { stop(); }

    std::string_view backend() const override { return "v4l2"; }
    std::string describe() const override { return "v4l2 " + device_->path + " (" + card_ + ")"; }

    CameraConfig configure(const CameraConfig& wanted) override {
        const std::string& path = device_->path;
        if (session_) throw CameraError("v4l2 camera " + path + ": configure while streaming");
        std::vector<PixelFormat> offered;
        std::vector<std::uint32_t> fourccs;
        for (std::uint32_t i = 0;; ++i) {
            v4l2_fmtdesc d{};
            d.index = i;
            d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            if (xioctl(device_->fd, VIDIOC_ENUM_FMT, &d) != 0) break;
            if (auto f = pixel_format_from_v4l2(d.pixelformat)) {
                offered.push_back(*f);
                fourccs.push_back(d.pixelformat);
            }
        }
        const PixelFormat chosen = choose_pixel_format(offered, wanted.pixel_format, "v4l2 camera " + path);
        std::uint32_t fourcc = v4l2_fourcc_for(chosen);
        for (std::size_t i = 0; i < offered.size(); ++i)
            if (offered[i] == chosen) fourcc = fourccs[i];  // MJPG or JPEG, as the device names it

        v4l2_format fmt{};
        fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(device_->fd, VIDIOC_G_FMT, &fmt) != 0)
            throw CameraError("v4l2 camera " + path + ": VIDIOC_G_FMT: " + errno_text());
        if (wanted.width > 0) fmt.fmt.pix.width = static_cast<std::uint32_t>(wanted.width);
        if (wanted.height > 0) fmt.fmt.pix.height = static_cast<std::uint32_t>(wanted.height);
        fmt.fmt.pix.pixelformat = fourcc;
        fmt.fmt.pix.field = V4L2_FIELD_NONE;
        if (xioctl(device_->fd, VIDIOC_S_FMT, &fmt) != 0)
            throw CameraError("v4l2 camera " + path + ": VIDIOC_S_FMT " + fourcc_to_string(fourcc) + ": " +
                              errno_text());
        if (fmt.fmt.pix.pixelformat != fourcc)
            throw CameraError("v4l2 camera " + path + ": asked for " + fourcc_to_string(fourcc) +
                              ", the driver chose " + fourcc_to_string(fmt.fmt.pix.pixelformat));
        if ((wanted.width > 0 && fmt.fmt.pix.width != static_cast<std::uint32_t>(wanted.width)) ||
            (wanted.height > 0 && fmt.fmt.pix.height != static_cast<std::uint32_t>(wanted.height)))
            throw CameraError("v4l2 camera " + path + ": " + std::to_string(wanted.width) + "x" +
                              std::to_string(wanted.height) + " " + fourcc_to_string(fourcc) +
                              " is not available; the driver offers " + std::to_string(fmt.fmt.pix.width) +
                              "x" + std::to_string(fmt.fmt.pix.height));
        CameraConfig c = wanted;
        c.width = static_cast<int>(fmt.fmt.pix.width);
        c.height = static_cast<int>(fmt.fmt.pix.height);
        c.pixel_format = chosen;
        stride_ = fmt.fmt.pix.bytesperline;

        apply_controls(wanted.controls);
        // The shortest frame duration allowed is the rate V4L2 runs at (it has no range to set).
        const double fps = wanted.controls.frame_duration_min_us
                               ? 1e6 / static_cast<double>(*wanted.controls.frame_duration_min_us)
                               : wanted.fps;
        if (fps > 0) {
            v4l2_streamparm parm{};
            parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            if (xioctl(device_->fd, VIDIOC_G_PARM, &parm) == 0 &&
                (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
                parm.parm.capture.timeperframe.numerator = 1000;
                parm.parm.capture.timeperframe.denominator =
                    static_cast<std::uint32_t>(std::lround(fps * 1000));
                if (xioctl(device_->fd, VIDIOC_S_PARM, &parm) != 0)
                    throw CameraError("v4l2 camera " + path + ": cannot set " + std::to_string(fps) +
                                      " fps: " + errno_text());
                const auto& tpf = parm.parm.capture.timeperframe;
                if (tpf.numerator > 0) c.fps = static_cast<double>(tpf.denominator) / tpf.numerator;
                if (std::abs(c.fps - fps) > 0.01 * fps)
                    throw CameraError("v4l2 camera " + path + ": " + std::to_string(fps) +
                                      " fps is not available; the driver chose " + std::to_string(c.fps));
            }
        }
        config_ = c;
        configured_ = true;
        return c;
    }

    // The board's camera controls through VIDIOC_S_CTRL, each checked against VIDIOC_QUERYCTRL first.
    void apply_controls(const CameraControls& controls) {
        const int fd = device_->fd;
        auto query = [fd](std::uint32_t id) -> std::optional<V4l2CtrlInfo> {
            v4l2_queryctrl q{};
            q.id = id;
            if (xioctl(fd, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) return std::nullopt;
            return V4l2CtrlInfo{q.minimum, q.maximum, q.default_value};
        };
        for (const auto& setting : v4l2_settings_for(controls, query, device_->path)) {
            v4l2_control ctrl{};
            ctrl.id = setting.id;
            ctrl.value = static_cast<std::int32_t>(setting.value);
            if (xioctl(fd, VIDIOC_S_CTRL, &ctrl) != 0)
                throw CameraError("v4l2 camera " + device_->path + ": " + setting.key + ": " + setting.name +
                                  " = " + std::to_string(setting.value) + ": " + errno_text());
        }
    }

    void start() override {
        if (session_) return;
        if (!configured_) configure(config_);
        const std::string& path = device_->path;
        auto s = std::make_shared<Session>();
        s->device = device_;
        v4l2_requestbuffers req{};
        req.count = static_cast<std::uint32_t>(std::max(2, config_.buffer_count));
        req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        req.memory = V4L2_MEMORY_MMAP;
        if (xioctl(device_->fd, VIDIOC_REQBUFS, &req) != 0)
            throw CameraError("v4l2 camera " + path + ": VIDIOC_REQBUFS: " + errno_text());
        if (req.count < 2)
            throw CameraError("v4l2 camera " + path + ": the driver granted fewer than 2 buffers");
        s->buffers.resize(req.count);
        for (std::uint32_t i = 0; i < req.count; ++i) {
            v4l2_buffer buf{};
            buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            buf.memory = V4L2_MEMORY_MMAP;
            buf.index = i;
            if (xioctl(device_->fd, VIDIOC_QUERYBUF, &buf) != 0)
                throw CameraError("v4l2 camera " + path + ": VIDIOC_QUERYBUF: " + errno_text());
            void* p =
                mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, device_->fd, buf.m.offset);
            if (p == MAP_FAILED) throw CameraError("v4l2 camera " + path + ": mmap: " + errno_text());
            s->buffers[i] = {p, buf.length};
            if (xioctl(device_->fd, VIDIOC_QBUF, &buf) != 0)
                throw CameraError("v4l2 camera " + path + ": VIDIOC_QBUF: " + errno_text());
        }
        v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(device_->fd, VIDIOC_STREAMON, &type) != 0)
            throw CameraError("v4l2 camera " + path + ": VIDIOC_STREAMON: " + errno_text());
        s->streaming = true;
        session_ = s;
        have_sequence_ = false;
    }

    void stop() override {
        if (!session_) return;
        {
            std::lock_guard lock(session_->mu);
            session_->streaming = false;
            v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            xioctl(device_->fd, VIDIOC_STREAMOFF, &type);
        }
        session_.reset();
    }

    CaptureStatus next(Frame& out, Nanos timeout_ns) override {
        if (!session_) return CaptureStatus::not_started;
        const std::string& path = device_->path;
        pollfd pfd{device_->fd, POLLIN, 0};
        const int timeout_ms = timeout_ns < 0 ? -1 : static_cast<int>((timeout_ns + 999'999) / 1'000'000);
        int r = 0;
        do {
            r = poll(&pfd, 1, timeout_ms);
        } while (r < 0 && errno == EINTR);
        if (r == 0) return CaptureStatus::timeout;
        if (r < 0) return fail("poll: " + errno_text());
        if (pfd.revents & (POLLERR | POLLHUP | POLLNVAL))
            return disconnected("the device reported an error (unplugged?)");

        v4l2_buffer buf{};
        buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        buf.memory = V4L2_MEMORY_MMAP;
        if (xioctl(device_->fd, VIDIOC_DQBUF, &buf) != 0) {
            if (errno == EAGAIN) return CaptureStatus::timeout;
            if (errno == ENODEV || errno == EIO)
                return disconnected(std::string("VIDIOC_DQBUF: ") + errno_text());
            return fail("VIDIOC_DQBUF: " + errno_text());
        }
        auto session = session_;
        const std::uint32_t index = buf.index;
        // Returns the buffer to the driver when the last holder lets go.
        std::shared_ptr<void> hold(nullptr, [session, index](void*) { session->requeue(index); });
        if (buf.flags & V4L2_BUF_FLAG_ERROR)
            return fail("the driver marked frame " + std::to_string(buf.sequence) + " as corrupt");

        const auto& mapping = session->buffers.at(index);
        RawBuffer raw;
        raw.format = config_.pixel_format;
        raw.data = static_cast<const std::uint8_t*>(mapping.start);
        raw.bytes = buf.bytesused ? buf.bytesused : mapping.length;
        raw.width = config_.width;
        raw.height = config_.height;
        raw.stride = raw.format == PixelFormat::mjpeg ? 0 : stride_;
        if (scratch_.u && scratch_.u->refcount > 1) scratch_ = cv::Mat();
        cv::Mat luma;
        bool view = false;
        std::string error;
        if (is_zero_copy(raw.format)) {
            if (!raw_to_luma(raw, jpeg_, path, luma, view, error)) return fail(error);
        } else {
            if (!raw_to_luma(raw, jpeg_, path, scratch_, view, error)) return fail(error);
            luma = scratch_;
            hold.reset();  // converted: the capture buffer can go back at once
        }

        const Nanos mono =
            static_cast<Nanos>(buf.timestamp.tv_sec) * 1'000'000'000LL + buf.timestamp.tv_usec * 1000LL;
        const Nanos offset = system_.realtime_ns() - system_.monotonic_ns();
        std::uint32_t dropped = 0;
        if (have_sequence_ && buf.sequence > last_sequence_ + 1) dropped = buf.sequence - last_sequence_ - 1;
        last_sequence_ = buf.sequence;
        have_sequence_ = true;

        out.luma = luma;
        out.monotonic_ns = mono;
        out.realtime_ns = mono + offset;
        out.sequence = buf.sequence;
        out.dropped_before = dropped;
        out.source = path;
        out.buffer = std::move(hold);
        ++stats_.delivered;
        stats_.dropped += dropped;
        return CaptureStatus::ok;
    }

  private:
    CaptureStatus fail(const std::string& why) {
        last_error_ = "v4l2 camera " + device_->path + ": " + why;
        ++stats_.errors;
        return CaptureStatus::error;
    }
    CaptureStatus disconnected(const std::string& why) {
        last_error_ = "v4l2 camera " + device_->path + " disconnected: " + why;
        return CaptureStatus::disconnected;
    }

    std::shared_ptr<Device> device_;
    std::string card_;
    std::shared_ptr<Session> session_;
    std::uint32_t stride_ = 0;
    bool configured_ = false;
    bool have_sequence_ = false;
    std::uint32_t last_sequence_ = 0;
    JpegDecoder jpeg_;
    cv::Mat scratch_;
    SystemClock system_;
};

}  // namespace

std::unique_ptr<Camera> make_v4l2_camera(const CameraOptions& options) {
    return std::make_unique<V4l2Camera>(options);
}

// Every /dev/video* node that is a streaming capture device, with its card name and formats/sizes.
std::vector<CameraInfo> list_v4l2_cameras() {
    std::vector<CameraInfo> out;
    for (int n = 0; n < 64; ++n) {
        const std::string path = "/dev/video" + std::to_string(n);
        const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (fd < 0) continue;
        v4l2_capability cap{};
        const bool ok = xioctl(fd, VIDIOC_QUERYCAP, &cap) == 0;
        const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
        if (ok && (caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING)) {
            CameraInfo info{"v4l2", path, reinterpret_cast<const char*>(cap.card), {}};
            for (std::uint32_t i = 0;; ++i) {
                v4l2_fmtdesc d{};
                d.index = i;
                d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
                if (xioctl(fd, VIDIOC_ENUM_FMT, &d) != 0) break;
                std::string line("stream ");
                line.append(fourcc_to_string(d.pixelformat)).append(":");
                for (std::uint32_t k = 0;; ++k) {
                    v4l2_frmsizeenum fs{};
                    fs.index = k;
                    fs.pixel_format = d.pixelformat;
                    if (xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs) != 0) break;
                    if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
                        line.append(" ").append(std::to_string(fs.discrete.width)).append("x");
                        line.append(std::to_string(fs.discrete.height));
                    } else {
                        line.append(" ").append(std::to_string(fs.stepwise.min_width)).append("x");
                        line.append(std::to_string(fs.stepwise.min_height)).append("-");
                        line.append(std::to_string(fs.stepwise.max_width)).append("x");
                        line.append(std::to_string(fs.stepwise.max_height));
                        break;
                    }
                }
                info.modes.push_back(line);
            }
            out.push_back(std::move(info));
        }
        ::close(fd);
    }
    return out;
}

}  // namespace internal
}  // namespace facecap::hal
