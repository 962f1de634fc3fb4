// Camera: a small device interface (configure, start, stop, a stream of luma frames) with backends by name.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/hal/clock.hpp"

namespace facecap::hal {

// A camera that cannot be opened or configured. what() names the device and the refused value.
class CameraError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Pixel formats a camera may deliver; every one is turned into an 8-bit luma plane.
enum class PixelFormat {
    automatic,  // the backend picks (zero-copy luma formats first)
    grey,       // 8-bit luma (V4L2 GREY, libcamera R8)
    y10,        // 10-bit luma in 16-bit little-endian containers (V4L2 Y10)
    y10p,       // 10-bit luma, MIPI CSI-2 packed: 4 pixels in 5 bytes (V4L2 Y10P, libcamera R10_CSI2P)
    yuyv,       // packed 4:2:2
    nv12,       // 4:2:0, Y plane then interleaved CbCr
    yuv420,     // 4:2:0 planar (I420 / YU12)
    mjpeg,      // motion JPEG, decoded with libjpeg-turbo
};
std::string_view pixel_format_name(PixelFormat f);
// "auto", "grey", "y10", "y10p", "yuyv", "nv12", "yuv420", "mjpeg".
std::optional<PixelFormat> parse_pixel_format(std::string_view name);
// Whether frames of this format can be handed out as a view on the capture buffer (no copy).
bool is_zero_copy(PixelFormat f);
// Negotiation shared by the device backends: `wanted` if offered, or for `automatic` the first offered
// of grey, nv12, yuv420, y10p, y10, yuyv, mjpeg. Throws CameraError naming `device`, the wanted format
// and the offered ones.
PixelFormat choose_pixel_format(const std::vector<PixelFormat>& offered, PixelFormat wanted,
                                const std::string& device);

// A sensor mode: the size (and bit depth, 0 = any) the sensor itself outputs before the ISP scales it.
struct SensorMode {
    int width = 0;
    int height = 0;
    int bit_depth = 0;
};

// The sensor controls a head-mounted rig sets (board keys camera.exposure_us, ...). The device backends
// apply them through libcamera controls and the configuration's orientation/sensor mode, or V4L2 controls;
// a control the device does not have is a CameraError naming it. Unset: the device's default. The sim
// camera ignores them.
struct CameraControls {
    bool auto_exposure = true;                  // AE (and AGC) on
    std::optional<std::int64_t> exposure_us;    // manual exposure time (with auto_exposure false)
    std::optional<double> analogue_gain;        // manual analogue gain (with auto_exposure false)
    std::optional<std::int64_t> frame_duration_min_us;  // frame-duration limits; unset: 1/fps
    std::optional<std::int64_t> frame_duration_max_us;
    bool hflip = false;
    bool vflip = false;
    int rotation = 0;  // 0 or 180 (a sensor flips, it does not transpose); 180 = hflip + vflip
    std::optional<SensorMode> sensor_mode;
};

struct CameraConfig {
    int width = 0;   // 0: the source's own size (sim) or the device default
    int height = 0;  //
    double fps = 0;  // 0: the source's own rate (Y4M) or the device default
    PixelFormat pixel_format = PixelFormat::automatic;
    int buffer_count = 4;  // capture buffers in flight (also the sim camera's queue depth for drops)
    CameraControls controls;
};

// One captured frame. `luma` is CV_8UC1 and may be a view with stride on the camera's buffer; it stays
// valid as long as `buffer` (shared by copies of the Frame) is held. Reset the Frame (or let it go)
// to give the buffer back to the camera: a consumer that holds every buffer stalls the camera.
struct Frame {
    cv::Mat luma;
    Nanos monotonic_ns = 0;  // capture time, CLOCK_MONOTONIC (or the Clock's for sim)
    Nanos realtime_ns = 0;   // the same instant on CLOCK_REALTIME
    std::uint64_t sequence = 0;
    std::uint32_t dropped_before = 0;  // frames lost between the previous delivered frame and this one
    std::string source;                // sim: the file stem (franck_00042); devices: the device name
    std::shared_ptr<void> buffer;      // keeps the capture buffer; its release returns it to the camera
    // With CaptureStatus::error: the camera knows the lost frame's slot (sequence, timestamps, source are
    // set, luma is empty), so it can be recorded as lost. The sim camera always does.
    bool unreadable = false;

    void release() {
        luma.release();
        buffer.reset();
    }
};

enum class CaptureStatus { ok, timeout, end_of_stream, disconnected, not_started, error };
std::string_view capture_status_name(CaptureStatus s);

struct CameraStats {
    std::uint64_t delivered = 0;
    std::uint64_t dropped = 0;
    std::uint64_t errors = 0;
};

class Camera {
  public:
    virtual ~Camera() = default;
    // Backend name ("v4l2", "libcamera", "sim") and a description for logs and manifests.
    virtual std::string_view backend() const = 0;
    virtual std::string describe() const = 0;
    // Negotiates size, rate and format; returns what is in effect. Throws CameraError naming the device
    // and the value that cannot be had. Only while stopped.
    virtual CameraConfig configure(const CameraConfig& wanted) = 0;
    virtual void start() = 0;  // throws CameraError
    virtual void stop() = 0;   // idempotent; frames still held stay valid until released
    // Waits up to timeout_ns (< 0: no limit; the sim camera waits on its Clock) for the next frame.
    // Hot path: returns a status, never throws; last_error() tells why on error/disconnected. On `error`
    // one frame was lost and the stream goes on (see Frame::unreadable).
    virtual CaptureStatus next(Frame& out, Nanos timeout_ns) = 0;

    const std::string& last_error() const { return last_error_; }
    const CameraStats& stats() const { return stats_; }
    const CameraConfig& config() const { return config_; }

  protected:
    std::string last_error_;
    CameraStats stats_;
    CameraConfig config_;
};

// A synthetic frame source for the sim camera (like libcamera's `virtual` pipeline's FrameGenerator):
// told the size once, then asked for frames by index.
class FrameGenerator {
  public:
    virtual ~FrameGenerator() = default;
    virtual void configure(cv::Size size) = 0;
    // Draws frame `index` into `luma` (CV_8UC1, already the configured size). False: end of stream.
    virtual bool generate(std::uint64_t index, cv::Mat& luma) = 0;
};

// How the sim camera spaces frames: `clock` sleeps on the Clock until each frame's time (and drops
// frames when the consumer falls behind, like a camera); `asfast` delivers as fast as consumed. In both
// modes frame n carries the timestamp start + n / fps.
enum class SimPacing { clock, asfast };

// What a backend needs to open a camera.
struct CameraOptions {
    // v4l2: device node (/dev/video0); libcamera: camera id, or index ("" or "0" = first camera);
    // sim: a directory of JPEG/PGM/PPM frames, a .y4m file or a single image file.
    std::string device;
    Clock* clock = nullptr;                     // required by sim; device backends use kernel timestamps
    std::shared_ptr<FrameGenerator> generator;  // sim: a synthetic source instead of `device`
    bool loop = false;                          // sim: start again after the last frame
    SimPacing pacing = SimPacing::clock;        // sim
    // libcamera: keep one frame in `frame_step` (libcamera's virtual camera shows each image 4 times), and
    // end the stream after `max_frames` kept frames (0: endless). For test sources such as the virtual camera.
    std::uint32_t frame_step = 1;
    std::uint64_t max_frames = 0;
    // libcamera: queue capture requests at most this often per second (0: as soon as a buffer is free), for a
    // camera with no frame timing of its own: libcamera's virtual camera completes a request when it is queued.
    double request_rate_hz = 0;
};

// One camera as `facecapd --list-cameras` prints it: id, model and the modes it offers.
struct CameraInfo {
    std::string backend;
    std::string id;
    std::string model;
    std::vector<std::string> modes;  // "1920x1080 NV12" ...; sensor modes "2028x1520 12-bit" where known
};
// The cameras a backend can open ("libcamera": every camera of the camera manager; "v4l2": /dev/video*
// capture nodes). Throws CameraError when the backend cannot be asked at all.
std::vector<CameraInfo> list_cameras(const std::string& backend);

using CameraFactory = std::function<std::unique_ptr<Camera>(const CameraOptions&)>;

// The registry of camera backends; "libcamera", "v4l2" and "sim" are always present.
void register_camera_backend(const std::string& name, CameraFactory factory);
std::vector<std::string> camera_backends();
// Throws CameraError "unknown camera backend 'x' (known: ...)" or the backend's own open error.
std::unique_ptr<Camera> create_camera(const std::string& backend, const CameraOptions& options);

}  // namespace facecap::hal
