// Capture-buffer layouts to 8-bit luma: Y10P unpacking, Y10, YUYV, planar Y views and MJPEG.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/image_io.hpp"

namespace facecap::hal {

// One row of MIPI CSI-2 RAW10 (Y10P): each group of 5 bytes holds the high 8 bits of 4 pixels, then a
// byte with their low 2 bits (pixel 0 in bits 1:0 ... pixel 3 in bits 7:6). A final partial group holds
// width % 4 pixels. Bytes needed: y10p_row_bytes(width).
std::size_t y10p_row_bytes(int width);
void unpack_y10p_row(const std::uint8_t* src, int width, std::uint16_t* dst);
// The high 8 bits of each Y10P pixel (no rounding: the same as unpacked >> 2).
void y10p_row_to_luma8(const std::uint8_t* src, int width, std::uint8_t* dst);
// Y10 (10 bits in little-endian 16-bit containers) >> 2, saturated.
void y10_row_to_luma8(const std::uint8_t* src, int width, std::uint8_t* dst);
// The Y samples of a YUYV row.
void yuyv_row_to_luma8(const std::uint8_t* src, int width, std::uint8_t* dst);

// A filled capture buffer described for conversion.
struct RawBuffer {
    PixelFormat format = PixelFormat::grey;
    const std::uint8_t* data = nullptr;
    std::size_t bytes = 0;  // bytes used in the buffer
    int width = 0;
    int height = 0;
    std::size_t stride = 0;  // bytes per line of the (first) plane
};

// Makes `out` the luma of `raw`: a view on raw.data for grey/nv12/yuv420 (`view` set true), otherwise a
// converted copy in `out` (reused when it has the size). Returns false with `error` set for a buffer too
// small for its format or a JPEG that does not decode. `name` goes into error messages.
bool raw_to_luma(const RawBuffer& raw, JpegDecoder& jpeg, const std::string& name, cv::Mat& out, bool& view,
                 std::string& error);

}  // namespace facecap::hal
