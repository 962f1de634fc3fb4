// PNG frames for the host tools (libspng; host builds only, FACECAP_HAVE_PNG).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace facecap::tools {

// Whether this build reads PNG frames (libspng found at configure time).
bool png_supported();

// A PNG as 8-bit luma (CV_8UC1), the same conventions as hal::read_luma: grey kept as it is, colour converted
// with BT.601 integer weights Y = (77 R + 150 G + 29 B + 128) >> 8, 16-bit samples scaled by rounding
// v * 255 / 65535, low bit depths expanded to 0..255, alpha ignored. Throws hal::ImageError naming `name` for
// a truncated, corrupt or oversized (> hal::kMaxImagePixels) file, or when PNG support is not built in.
cv::Mat decode_png_luma(const std::uint8_t* data, std::size_t size, const std::string& name);
cv::Mat read_png_luma(const std::filesystem::path& file);

// Whether `data` starts with the PNG signature.
bool is_png(const std::uint8_t* data, std::size_t size);

}  // namespace facecap::tools
