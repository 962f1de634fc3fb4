// Camera formats, negotiation and the registry of backends.
#include "facecap/hal/camera.hpp"

#include <map>
#include <mutex>

#include "facecap/hal/internal/backends.hpp"

namespace facecap::hal {
namespace {

struct FormatName {
    PixelFormat format;
    const char* name;
};
constexpr FormatName kFormatNames[] = {
    {PixelFormat::automatic, "auto"}, {PixelFormat::grey, "grey"},   {PixelFormat::y10, "y10"},
    {PixelFormat::y10p, "y10p"},      {PixelFormat::yuyv, "yuyv"},   {PixelFormat::nv12, "nv12"},
    {PixelFormat::yuv420, "yuv420"},  {PixelFormat::mjpeg, "mjpeg"},
};

struct Registry {
    std::mutex mu;
    std::map<std::string, CameraFactory> factories;
};

Registry& registry() {
    static Registry* r = [] {
        auto* reg = new Registry;
        reg->factories["sim"] = internal::make_sim_camera;
        reg->factories["v4l2"] = internal::make_v4l2_camera;
        reg->factories["libcamera"] = internal::make_libcamera_camera;
        return reg;
    }();
    return *r;
}

}  // namespace

std::string_view pixel_format_name(PixelFormat f) {
    for (const auto& n : kFormatNames)
        if (n.format == f) return n.name;
    return "?";
}

std::optional<PixelFormat> parse_pixel_format(std::string_view name) {
    for (const auto& n : kFormatNames)
        if (name == n.name) return n.format;
    return std::nullopt;
}

bool is_zero_copy(PixelFormat f) {
    return f == PixelFormat::grey || f == PixelFormat::nv12 || f == PixelFormat::yuv420;
}

PixelFormat choose_pixel_format(const std::vector<PixelFormat>& offered, PixelFormat wanted,
                                const std::string& device) {
    auto has = [&](PixelFormat f) {
        for (PixelFormat o : offered)
            if (o == f) return true;
        return false;
    };
    if (wanted != PixelFormat::automatic) {
        if (has(wanted)) return wanted;
    } else {
        for (PixelFormat f : {PixelFormat::grey, PixelFormat::nv12, PixelFormat::yuv420, PixelFormat::y10p,
                              PixelFormat::y10, PixelFormat::yuyv, PixelFormat::mjpeg})
            if (has(f)) return f;
    }
    std::string list;
    for (PixelFormat o : offered) list += (list.empty() ? "" : ", ") + std::string(pixel_format_name(o));
    throw CameraError(device + ": pixel format '" + std::string(pixel_format_name(wanted)) +
                      "' is not available; the camera offers " +
                      (list.empty() ? std::string("no format facecap can read") : list));
}

std::string_view capture_status_name(CaptureStatus s) {
    switch (s) {
        case CaptureStatus::ok:
            return "ok";
        case CaptureStatus::timeout:
            return "timeout";
        case CaptureStatus::end_of_stream:
            return "end of stream";
        case CaptureStatus::disconnected:
            return "disconnected";
        case CaptureStatus::not_started:
            return "not started";
        case CaptureStatus::error:
            return "error";
    }
    return "?";
}

void register_camera_backend(const std::string& name, CameraFactory factory) {
    auto& r = registry();
    std::lock_guard lock(r.mu);
    r.factories[name] = std::move(factory);
}

std::vector<std::string> camera_backends() {
    auto& r = registry();
    std::lock_guard lock(r.mu);
    std::vector<std::string> names;
    for (const auto& [name, f] : r.factories) names.push_back(name);
    return names;
}

std::unique_ptr<Camera> create_camera(const std::string& backend, const CameraOptions& options) {
    CameraFactory factory;
    {
        auto& r = registry();
        std::lock_guard lock(r.mu);
        auto it = r.factories.find(backend);
        if (it != r.factories.end()) factory = it->second;
    }
    if (!factory) {
        std::string known;
        for (const auto& n : camera_backends()) known += (known.empty() ? "" : ", ") + n;
        throw CameraError("unknown camera backend '" + backend + "' (known: " + known + ")");
    }
    return factory(options);
}

std::vector<CameraInfo> list_cameras(const std::string& backend) {
    if (backend == "libcamera") return internal::list_libcamera_cameras();
    if (backend == "v4l2") return internal::list_v4l2_cameras();
    throw CameraError("cannot list cameras of backend '" + backend + "' (libcamera or v4l2)");
}

}  // namespace facecap::hal
