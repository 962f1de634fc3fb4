// The board's camera controls as V4L2 control values, over a device described by its VIDIOC_QUERYCTRL
// answers (no device needed); what libcamera's virtual camera supports is tested in the trixie stage.
#include <linux/videodev2.h>

#include <map>

#include <gtest/gtest.h>

#include "facecap/hal/internal/v4l2_controls.hpp"

using namespace facecap::hal;
using namespace facecap::hal::internal;

namespace {

// A UVC webcam's controls (ranges as a Logitech C920 reports them).
V4l2CtrlQuery webcam() {
    static const std::map<std::uint32_t, V4l2CtrlInfo> ctrls = {
        {V4L2_CID_EXPOSURE_AUTO, {0, 3, 3}},
        {V4L2_CID_EXPOSURE_ABSOLUTE, {3, 2047, 250}},
        {V4L2_CID_GAIN, {0, 255, 64}},
    };
    return [](std::uint32_t id) -> std::optional<V4l2CtrlInfo> {
        auto it = ctrls.find(id);
        if (it == ctrls.end()) return std::nullopt;
        return it->second;
    };
}
// A mono CSI sensor node with flips and analogue gain but no auto exposure.
V4l2CtrlQuery sensor() {
    static const std::map<std::uint32_t, V4l2CtrlInfo> ctrls = {
        {V4L2_CID_ANALOGUE_GAIN, {16, 248, 16}},
        {V4L2_CID_HFLIP, {0, 1, 0}},
        {V4L2_CID_VFLIP, {0, 1, 0}},
    };
    return [](std::uint32_t id) -> std::optional<V4l2CtrlInfo> {
        auto it = ctrls.find(id);
        if (it == ctrls.end()) return std::nullopt;
        return it->second;
    };
}

std::map<std::uint32_t, std::int64_t> values(const std::vector<V4l2Setting>& s) {
    std::map<std::uint32_t, std::int64_t> m;
    for (const auto& v : s) m[v.id] = v.value;
    return m;
}

std::string error_of(const CameraControls& c, const V4l2CtrlQuery& q) {
    try {
        v4l2_settings_for(c, q, "/dev/video0");
    } catch (const CameraError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(V4l2Controls, DefaultsSetNothingTheDeviceLacks) {
    EXPECT_TRUE(v4l2_settings_for({}, webcam(), "/dev/video0").empty());
    // Flips off are written where the device has them, so a previous user's flip does not stay.
    EXPECT_EQ(values(v4l2_settings_for({}, sensor(), "/dev/video0")),
              (std::map<std::uint32_t, std::int64_t>{{V4L2_CID_HFLIP, 0}, {V4L2_CID_VFLIP, 0}}));
}

TEST(V4l2Controls, ManualExposureAndGain) {
    CameraControls c;
    c.auto_exposure = false;
    c.exposure_us = 8000;
    c.analogue_gain = 2.0;
    const auto v = values(v4l2_settings_for(c, webcam(), "/dev/video0"));
    EXPECT_EQ(v.at(V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
    EXPECT_EQ(v.at(V4L2_CID_EXPOSURE_ABSOLUTE), 80);  // 100 us units
    EXPECT_EQ(v.at(V4L2_CID_GAIN), 128);              // twice the default
    c.exposure_us = 300'000;
    EXPECT_EQ(error_of(c, webcam()),
              "v4l2 camera /dev/video0: camera.exposure_us: V4L2_CID_EXPOSURE_ABSOLUTE 3000 is outside the "
              "device's range 3..2047");
}

TEST(V4l2Controls, FlipsAndRotation) {
    CameraControls c;
    c.rotation = 180;
    auto v = values(v4l2_settings_for(c, sensor(), "/dev/video0"));
    EXPECT_EQ(v.at(V4L2_CID_HFLIP), 1);
    EXPECT_EQ(v.at(V4L2_CID_VFLIP), 1);
    c.hflip = true;  // rotated 180 and mirrored = upside down only
    v = values(v4l2_settings_for(c, sensor(), "/dev/video0"));
    EXPECT_EQ(v.at(V4L2_CID_HFLIP), 0);
    EXPECT_EQ(v.at(V4L2_CID_VFLIP), 1);
    CameraControls h;
    h.hflip = true;
    EXPECT_EQ(error_of(h, webcam()), "v4l2 camera /dev/video0: camera.hflip: the device has no V4L2_CID_HFLIP control");
}

TEST(V4l2Controls, MissingControlsAndSensorModeAreNamed) {
    CameraControls c;
    c.auto_exposure = false;
    EXPECT_EQ(error_of(c, sensor()),
              "v4l2 camera /dev/video0: camera.auto_exposure: the device has no V4L2_CID_EXPOSURE_AUTO control");
    CameraControls g;
    g.auto_exposure = true;
    g.analogue_gain = 4;
    EXPECT_EQ(values(v4l2_settings_for(g, sensor(), "/dev/video0")).at(V4L2_CID_ANALOGUE_GAIN), 64);
    g.analogue_gain = 16;
    EXPECT_NE(error_of(g, sensor()).find("V4L2_CID_ANALOGUE_GAIN 256 is outside the device's range 16..248"),
              std::string::npos);
    CameraControls m;
    m.sensor_mode = SensorMode{2028, 1520, 12};
    EXPECT_NE(error_of(m, webcam()).find("camera.sensor_mode: a V4L2 capture node has no sensor mode"),
              std::string::npos);
}
