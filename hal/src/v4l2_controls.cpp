// Board camera controls -> V4L2 control values (see v4l2_controls.hpp).
#include "facecap/hal/internal/v4l2_controls.hpp"

#include <linux/videodev2.h>

#include <cmath>

namespace facecap::hal::internal {
namespace {

struct Builder {
    const V4l2CtrlQuery& query;
    const std::string& device;
    std::vector<V4l2Setting> out;

    [[noreturn]] void fail(const std::string& key, const std::string& why) const {
        throw CameraError("v4l2 camera " + device + ": " + key + ": " + why);
    }
    V4l2CtrlInfo need(std::uint32_t id, const char* name, const std::string& key) const {
        const auto info = query(id);
        if (!info) fail(key, std::string("the device has no ") + name + " control");
        return *info;
    }
    void set(std::uint32_t id, const char* name, const std::string& key, std::int64_t value,
             const V4l2CtrlInfo& info) {
        if (value < info.minimum || value > info.maximum)
            fail(key, std::string(name) + " " + std::to_string(value) + " is outside the device's range " +
                          std::to_string(info.minimum) + ".." + std::to_string(info.maximum));
        out.push_back({id, value, name, key});
    }
    // A boolean control: set where asked for (true) or where the device has it (false, back to normal).
    void flag(std::uint32_t id, const char* name, const std::string& key, bool on) {
        if (!on) {
            if (const auto info = query(id)) set(id, name, key, 0, *info);
            return;
        }
        set(id, name, key, 1, need(id, name, key));
    }
};

}  // namespace

std::vector<V4l2Setting> v4l2_settings_for(const CameraControls& c, const V4l2CtrlQuery& query,
                                           const std::string& device) {
    Builder b{query, device, {}};
    if (c.sensor_mode)
        b.fail("camera.sensor_mode",
               "a V4L2 capture node has no sensor mode apart from its format (use camera.width/height)");
    if (!c.auto_exposure) {
        const auto info = b.need(V4L2_CID_EXPOSURE_AUTO, "V4L2_CID_EXPOSURE_AUTO", "camera.auto_exposure");
        b.set(V4L2_CID_EXPOSURE_AUTO, "V4L2_CID_EXPOSURE_AUTO", "camera.auto_exposure", V4L2_EXPOSURE_MANUAL,
              info);
    }
    if (c.exposure_us) {
        const char* name = "V4L2_CID_EXPOSURE_ABSOLUTE";
        const auto info = b.need(V4L2_CID_EXPOSURE_ABSOLUTE, name, "camera.exposure_us");
        b.set(V4L2_CID_EXPOSURE_ABSOLUTE, name, "camera.exposure_us", std::llround(*c.exposure_us / 100.0),
              info);
    }
    if (c.analogue_gain) {
        std::uint32_t id = V4L2_CID_ANALOGUE_GAIN;
        const char* name = "V4L2_CID_ANALOGUE_GAIN";
        auto info = query(id);
        if (!info) {
            id = V4L2_CID_GAIN;
            name = "V4L2_CID_GAIN";
            info = b.need(id, "V4L2_CID_ANALOGUE_GAIN or V4L2_CID_GAIN", "camera.analogue_gain");
        }
        const double unit = info->default_value > 0 ? static_cast<double>(info->default_value)
                                                    : static_cast<double>(std::max<std::int64_t>(1, info->minimum));
        b.set(id, name, "camera.analogue_gain", std::llround(*c.analogue_gain * unit), *info);
    }
    const bool h = c.hflip != (c.rotation == 180), v = c.vflip != (c.rotation == 180);
    const std::string flip_key = c.rotation == 180 ? "camera.rotation" : "camera.hflip";
    b.flag(V4L2_CID_HFLIP, "V4L2_CID_HFLIP", flip_key, h);
    b.flag(V4L2_CID_VFLIP, "V4L2_CID_VFLIP", c.rotation == 180 ? "camera.rotation" : "camera.vflip", v);
    return b.out;
}

}  // namespace facecap::hal::internal
