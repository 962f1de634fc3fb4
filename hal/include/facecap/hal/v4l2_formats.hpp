// V4L2 fourcc codes and their mapping to facecap pixel formats (kept apart so tests need no device).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "facecap/hal/camera.hpp"

namespace facecap::hal {

// "GREY", "Y10P", ... (non-printable bytes as '?').
std::string fourcc_to_string(std::uint32_t fourcc);
// The facecap format for a V4L2 fourcc: GREY, Y10, Y10P, YUYV, NV12, YU12 (YUV420), MJPG and JPEG.
std::optional<PixelFormat> pixel_format_from_v4l2(std::uint32_t fourcc);
// The V4L2 fourcc for a (non-automatic) facecap format.
std::uint32_t v4l2_fourcc_for(PixelFormat f);

}  // namespace facecap::hal
