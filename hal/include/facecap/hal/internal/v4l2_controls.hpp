// The board's camera controls as V4L2 control values: a pure mapping over what the device reports
// (VIDIOC_QUERYCTRL), so it is tested without a device; v4l2_camera.cpp sets the values with VIDIOC_S_CTRL.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "facecap/hal/camera.hpp"

namespace facecap::hal::internal {

struct V4l2CtrlInfo {
    std::int64_t minimum = 0;
    std::int64_t maximum = 0;
    std::int64_t default_value = 0;
};
// The device's control `id`, or nullopt when it has none (or it is disabled).
using V4l2CtrlQuery = std::function<std::optional<V4l2CtrlInfo>(std::uint32_t id)>;

struct V4l2Setting {
    std::uint32_t id = 0;
    std::int64_t value = 0;
    std::string name;  // "V4L2_CID_HFLIP", for errors
    std::string key;   // the board key it comes from
};

// Exposure (V4L2_CID_EXPOSURE_AUTO manual + V4L2_CID_EXPOSURE_ABSOLUTE, 100 us units), analogue gain
// (V4L2_CID_ANALOGUE_GAIN, else V4L2_CID_GAIN, as a factor of the control's default), flips and 180 degree
// rotation (V4L2_CID_HFLIP/VFLIP). Throws CameraError naming `device`, the board key and the control when
// the device lacks a control that is asked for, or the value is out of its range; a sensor mode is refused
// (a V4L2 capture node has none apart from its format).
std::vector<V4l2Setting> v4l2_settings_for(const CameraControls& c, const V4l2CtrlQuery& query,
                                           const std::string& device);

}  // namespace facecap::hal::internal
