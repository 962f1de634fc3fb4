// The one seam for libcamera calls whose form changes between releases. libcamera has no stable API or ABI
// across 0.x: every difference between the versions facecap builds against (bookworm's 0.0.3, trixie's 0.5,
// Raspberry Pi's own builds) is a branch on FACECAP_LIBCAMERA_AT_LEAST here, never in the backend itself.
#pragma once

#include <libcamera/camera.h>
#include <libcamera/control_ids.h>
#include <libcamera/controls.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/request.h>
#include <libcamera/property_ids.h>
#include <libcamera/stream.h>
#include <libcamera/version.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "facecap/hal/camera.hpp"

// True when the libcamera built against is at least MAJOR.MINOR.
#define FACECAP_LIBCAMERA_AT_LEAST(major, minor) \
    (LIBCAMERA_VERSION_MAJOR > (major) || (LIBCAMERA_VERSION_MAJOR == (major) && LIBCAMERA_VERSION_MINOR >= (minor)))

namespace facecap::hal::internal::lc {


// One stream for continuous capture.
inline std::unique_ptr<libcamera::CameraConfiguration> generate_capture_config(libcamera::Camera& camera) {
    return camera.generateConfiguration({libcamera::StreamRole::VideoRecording});
}

// Controls for Camera::start, checked against what the camera supports.
inline libcamera::ControlList make_start_controls(libcamera::Camera& camera) {
    return libcamera::ControlList(camera.controls());
}

inline bool has_control(const libcamera::Camera& camera, const libcamera::ControlId& id) {
    return camera.controls().find(&id) != camera.controls().end();
}

// Auto exposure and gain on or off. 0.5 and later split AeEnable into ExposureTimeMode and AnalogueGainMode
// (AeEnable stays as a shorthand); use the split controls where the camera has them. False: no such control.
inline bool set_auto_exposure(libcamera::Camera& camera, libcamera::ControlList& controls, bool on) {
#if FACECAP_LIBCAMERA_AT_LEAST(0, 5)
    namespace c = libcamera::controls;
    if (has_control(camera, c::ExposureTimeMode) && has_control(camera, c::AnalogueGainMode)) {
        controls.set(c::ExposureTimeMode, on ? c::ExposureTimeModeAuto : c::ExposureTimeModeManual);
        controls.set(c::AnalogueGainMode, on ? c::AnalogueGainModeAuto : c::AnalogueGainModeManual);
        return true;
    }
#endif
    if (!has_control(camera, libcamera::controls::AeEnable)) return false;
    controls.set(libcamera::controls::AeEnable, on);
    return true;
}

// Sets the frame-duration limits [min, max] in microseconds; false when the camera has no such control.
inline bool set_frame_duration_limits(libcamera::Camera& camera, libcamera::ControlList& controls,
                                      std::int64_t min_us, std::int64_t max_us) {
    if (!has_control(camera, libcamera::controls::FrameDurationLimits)) return false;
    controls.set(libcamera::controls::FrameDurationLimits, {min_us, max_us});
    return true;
}

// Horizontal/vertical flip and 0/180 degree rotation in the configuration: Transform up to 0.1,
// Orientation from 0.2 on (the image's orientation relative to the sensor's native one).
#if FACECAP_LIBCAMERA_AT_LEAST(0, 2)
inline libcamera::Orientation wanted_flips(bool hflip, bool vflip, int rotation) {
    const bool h = hflip != (rotation == 180), v = vflip != (rotation == 180);
    using O = libcamera::Orientation;
    return h && v ? O::Rotate180 : h ? O::Rotate0Mirror : v ? O::Rotate180Mirror : O::Rotate0;
}
inline void set_flips(libcamera::CameraConfiguration& config, bool hflip, bool vflip, int rotation) {
    config.orientation = wanted_flips(hflip, vflip, rotation);
}
// Whether validate() kept the flips set_flips asked for (a camera that cannot flip adjusts them away).
inline bool flips_kept(const libcamera::CameraConfiguration& config, bool hflip, bool vflip, int rotation) {
    return config.orientation == wanted_flips(hflip, vflip, rotation);
}
#else
inline libcamera::Transform wanted_flips(bool hflip, bool vflip, int rotation) {
    const bool h = hflip != (rotation == 180), v = vflip != (rotation == 180);
    using T = libcamera::Transform;
    return h && v ? T::Rot180 : h ? T::HFlip : v ? T::VFlip : T::Identity;
}
inline void set_flips(libcamera::CameraConfiguration& config, bool hflip, bool vflip, int rotation) {
    config.transform = wanted_flips(hflip, vflip, rotation);
}
inline bool flips_kept(const libcamera::CameraConfiguration& config, bool hflip, bool vflip, int rotation) {
    return config.transform == wanted_flips(hflip, vflip, rotation);
}
#endif

// The sensor mode (output size and bit depth): SensorConfiguration from 0.2 on. False where this libcamera
// has no way to ask for one (0.0.x/0.1: only through a raw stream, which facecap does not configure).
inline bool set_sensor_mode(libcamera::CameraConfiguration& config, const SensorMode& m) {
#if FACECAP_LIBCAMERA_AT_LEAST(0, 2)
    libcamera::SensorConfiguration sensor;
    sensor.outputSize = libcamera::Size(static_cast<unsigned>(m.width), static_cast<unsigned>(m.height));
    sensor.bitDepth = static_cast<unsigned>(m.bit_depth);
    config.sensorConfig = sensor;
    return true;
#else
    (void)config;
    (void)m;
    return false;
#endif
}

// The camera's model name (property Model), or "". The property is a std::string in 0.0.3 and 0.4 and a
// std::string_view in 0.7 (found by the trixie stage compiling against trixie-backports' 0.7.1).
inline std::string camera_model(const libcamera::Camera& camera) {
    const auto model = camera.properties().get(libcamera::properties::Model);
    return model ? std::string(*model) : std::string();
}


// The sensor's start-of-exposure time from request metadata, when the pipeline reports it.
inline std::optional<std::int64_t> sensor_timestamp(const libcamera::ControlList& metadata) {
    return metadata.get(libcamera::controls::SensorTimestamp);
}

inline int plane_fd(const libcamera::FrameBuffer::Plane& plane) {
    return plane.fd.get();
}

inline void reuse_request(libcamera::Request& request) {
    request.reuse(libcamera::Request::ReuseBuffers);
}

// Before 0.5 a pipeline may complete a buffer without writing its metadata (the virtual camera of 0.4
// leaves status, sequence and bytesused as they were; a fresh FrameBuffer's are indeterminate). Start each
// queued buffer from "success, sequence 0, nothing used": a pipeline that fills them overwrites it, one
// that cancels the buffer still says so. The metadata object is not const, only the accessor.
inline void prepare_buffers(libcamera::Request& request) {
#if !FACECAP_LIBCAMERA_AT_LEAST(0, 5)
    for (const auto& [stream, buffer] : request.buffers()) {
        auto& meta = const_cast<libcamera::FrameMetadata&>(buffer->metadata());
        meta.status = libcamera::FrameMetadata::FrameSuccess;
        meta.sequence = 0;
        meta.timestamp = 0;
        for (auto& p : meta.planes()) p.bytesused = 0;
    }
#else
    (void)request;
#endif
}

inline std::optional<PixelFormat> to_facecap(const libcamera::PixelFormat& f) {
    namespace fm = libcamera::formats;
    if (f == fm::R8) return PixelFormat::grey;
    if (f == fm::R10_CSI2P) return PixelFormat::y10p;
    if (f == fm::R10) return PixelFormat::y10;
    if (f == fm::YUYV) return PixelFormat::yuyv;
    if (f == fm::NV12) return PixelFormat::nv12;
    if (f == fm::YUV420) return PixelFormat::yuv420;
    if (f == fm::MJPEG) return PixelFormat::mjpeg;
    return std::nullopt;
}

inline libcamera::PixelFormat to_libcamera(PixelFormat f) {
    namespace fm = libcamera::formats;
    switch (f) {
        case PixelFormat::grey:
            return fm::R8;
        case PixelFormat::y10p:
            return fm::R10_CSI2P;
        case PixelFormat::y10:
            return fm::R10;
        case PixelFormat::yuyv:
            return fm::YUYV;
        case PixelFormat::nv12:
            return fm::NV12;
        case PixelFormat::yuv420:
            return fm::YUV420;
        case PixelFormat::mjpeg:
            return fm::MJPEG;
        case PixelFormat::automatic:
            break;
    }
    return {};
}

}  // namespace facecap::hal::internal::lc
