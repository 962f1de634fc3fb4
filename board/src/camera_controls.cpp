// Camera control keys: cross-key validation and the hal::CameraControls they make.
#include "camera_controls.hpp"

#include <charconv>

#include "facecap/board/factory.hpp"

namespace facecap::board {
namespace {
bool parse_int(std::string_view s, int& v) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size() && v > 0;
}
}  // namespace

std::optional<hal::SensorMode> parse_sensor_mode(const std::string& text) {
    hal::SensorMode m;
    const auto x = text.find('x');
    if (x == std::string::npos) return std::nullopt;
    const auto colon = text.find(':', x);
    const std::string_view t(text);
    if (!parse_int(t.substr(0, x), m.width)) return std::nullopt;
    if (!parse_int(t.substr(x + 1, colon == std::string::npos ? std::string::npos : colon - x - 1), m.height))
        return std::nullopt;
    if (colon != std::string::npos && (!parse_int(t.substr(colon + 1), m.bit_depth) || m.bit_depth > 16))
        return std::nullopt;
    if (m.width > 16384 || m.height > 16384) return std::nullopt;
    return m;
}

void validate_camera_controls(const BoardConfig& b) {
    const std::string f = b.file().string();
    const std::string backend = b.text("camera.backend");
    for (const char* key : {"camera.exposure_us", "camera.analogue_gain"})
        if (b.has(key) && b.boolean("camera.auto_exposure"))
            throw BoardError(f, key, "is a manual setting: it needs camera.auto_exposure: false");
    if (b.has("camera.frame_duration_us")) {
        const auto& d = b.numbers("camera.frame_duration_us");
        if (d[0] > d[1])
            throw BoardError(f, "camera.frame_duration_us", "[min, max]: the minimum is above the maximum");
        if (b.has("camera.exposure_us") && static_cast<double>(b.integer("camera.exposure_us")) > d[1])
            throw BoardError(f, "camera.exposure_us",
                             "is longer than the longest frame (camera.frame_duration_us max)");
    } else if (b.has("camera.exposure_us") && b.integer("camera.exposure_us") > 1e6 / b.number("camera.fps")) {
        throw BoardError(f, "camera.exposure_us", "is longer than one frame at camera.fps");
    }
    if (b.has("camera.sensor_mode") && !parse_sensor_mode(b.text("camera.sensor_mode")))
        throw BoardError(f, "camera.sensor_mode",
                         "'" + b.text("camera.sensor_mode") + "': expected WIDTHxHEIGHT or WIDTHxHEIGHT:BITS");
    if (backend != "libcamera") {
        if (b.has("camera.sensor_mode") && backend == "v4l2")
            throw BoardError(f, "camera.sensor_mode", "needs camera.backend: libcamera");
        for (const char* key : {"camera.frame_step", "camera.max_frames"})
            if (b.integer(key) != (std::string_view(key) == "camera.frame_step" ? 1 : 0))
                throw BoardError(f, key, "needs camera.backend: libcamera");
        if (b.boolean("camera.paced")) throw BoardError(f, "camera.paced", "needs camera.backend: libcamera");
    }
}

hal::CameraControls camera_controls(const BoardConfig& b) {
    hal::CameraControls c;
    c.auto_exposure = b.boolean("camera.auto_exposure");
    if (b.has("camera.exposure_us")) c.exposure_us = b.integer("camera.exposure_us");
    if (b.has("camera.analogue_gain")) c.analogue_gain = b.number("camera.analogue_gain");
    if (b.has("camera.frame_duration_us")) {
        const auto& d = b.numbers("camera.frame_duration_us");
        c.frame_duration_min_us = static_cast<std::int64_t>(d[0]);
        c.frame_duration_max_us = static_cast<std::int64_t>(d[1]);
    }
    c.hflip = b.boolean("camera.hflip");
    c.vflip = b.boolean("camera.vflip");
    c.rotation = static_cast<int>(b.integer("camera.rotation"));
    if (b.has("camera.sensor_mode")) c.sensor_mode = parse_sensor_mode(b.text("camera.sensor_mode"));
    return c;
}

}  // namespace facecap::board
