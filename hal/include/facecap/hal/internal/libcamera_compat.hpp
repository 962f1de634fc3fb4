// The one seam for libcamera calls whose form changes between releases (written against bookworm's 0.0.3;
// newer upstream releases and Raspberry Pi's libcamera build get their branches here).
#pragma once

#include <libcamera/camera.h>
#include <libcamera/control_ids.h>
#include <libcamera/controls.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>
#include <libcamera/version.h>

#include <cstdint>
#include <memory>
#include <optional>

#include "facecap/hal/camera.hpp"

namespace facecap::hal::internal::lc {

#if LIBCAMERA_VERSION_MAJOR != 0 || LIBCAMERA_VERSION_MINOR > 0
#warning "libcamera newer than 0.0.x: check every function of libcamera_compat.hpp against its API"
#endif

// One stream for continuous capture.
inline std::unique_ptr<libcamera::CameraConfiguration> generate_capture_config(libcamera::Camera& camera) {
    return camera.generateConfiguration({libcamera::StreamRole::VideoRecording});
}

// Controls for Camera::start, checked against what the camera supports.
inline libcamera::ControlList make_start_controls(libcamera::Camera& camera) {
    return libcamera::ControlList(camera.controls());
}

// Fixes the frame duration (1/fps) when the camera has the control; false when it does not.
inline bool set_frame_duration(libcamera::Camera& camera, libcamera::ControlList& controls, std::int64_t us) {
    if (camera.controls().find(&libcamera::controls::FrameDurationLimits) == camera.controls().end())
        return false;
    controls.set(libcamera::controls::FrameDurationLimits, {us, us});
    return true;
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
