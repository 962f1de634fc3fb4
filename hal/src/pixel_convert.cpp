// Capture-buffer layouts to 8-bit luma.
#include "facecap/hal/pixel_convert.hpp"

#include <algorithm>

namespace facecap::hal {

std::size_t y10p_row_bytes(int width) {
    const std::size_t w = static_cast<std::size_t>(width);
    return (w / 4) * 5 + (w % 4 ? w % 4 + 1 : 0);
}

void unpack_y10p_row(const std::uint8_t* src, int width, std::uint16_t* dst) {
    int x = 0;
    for (; x + 4 <= width; x += 4, src += 5) {
        const unsigned low = src[4];
        for (int k = 0; k < 4; ++k)
            dst[x + k] = static_cast<std::uint16_t>((unsigned{src[k]} << 2) | ((low >> (2 * k)) & 3u));
    }
    const int rest = width - x;
    if (rest > 0) {
        const unsigned low = src[rest];
        for (int k = 0; k < rest; ++k)
            dst[x + k] = static_cast<std::uint16_t>((unsigned{src[k]} << 2) | ((low >> (2 * k)) & 3u));
    }
}

void y10p_row_to_luma8(const std::uint8_t* src, int width, std::uint8_t* dst) {
    int x = 0;
    for (; x + 4 <= width; x += 4, src += 5) {
        dst[x] = src[0];
        dst[x + 1] = src[1];
        dst[x + 2] = src[2];
        dst[x + 3] = src[3];
    }
    for (int k = 0; x + k < width; ++k) dst[x + k] = src[k];
}

void y10_row_to_luma8(const std::uint8_t* src, int width, std::uint8_t* dst) {
    for (int x = 0; x < width; ++x) {
        const unsigned v = unsigned{src[2 * x]} | (unsigned{src[2 * x + 1]} << 8);
        dst[x] = static_cast<std::uint8_t>(std::min(255u, v >> 2));
    }
}

void yuyv_row_to_luma8(const std::uint8_t* src, int width, std::uint8_t* dst) {
    for (int x = 0; x < width; ++x) dst[x] = src[2 * x];
}

bool raw_to_luma(const RawBuffer& raw, JpegDecoder& jpeg, const std::string& name, cv::Mat& out, bool& view,
                 std::string& error) {
    view = false;
    if (raw.width <= 0 || raw.height <= 0 || !raw.data) {
        error = name + ": empty buffer";
        return false;
    }
    if (raw.format == PixelFormat::mjpeg) {
        try {
            jpeg.decode_luma(raw.data, raw.bytes, name, out);
        } catch (const ImageError& e) {
            error = e.what();
            return false;
        }
        if (out.cols != raw.width || out.rows != raw.height) {
            error = name + ": MJPEG frame is " + std::to_string(out.cols) + "x" + std::to_string(out.rows) +
                    ", stream is " + std::to_string(raw.width) + "x" + std::to_string(raw.height);
            return false;
        }
        return true;
    }
    std::size_t min_row = 0;
    switch (raw.format) {
        case PixelFormat::grey:
        case PixelFormat::nv12:
        case PixelFormat::yuv420:
            min_row = static_cast<std::size_t>(raw.width);
            break;
        case PixelFormat::y10:
        case PixelFormat::yuyv:
            min_row = 2 * static_cast<std::size_t>(raw.width);
            break;
        case PixelFormat::y10p:
            min_row = y10p_row_bytes(raw.width);
            break;
        default:
            error = name + ": no luma conversion for format " + std::string(pixel_format_name(raw.format));
            return false;
    }
    const std::size_t stride = raw.stride ? raw.stride : min_row;
    if (stride < min_row) {
        error = name + ": stride " + std::to_string(stride) + " is less than a row of " +
                std::to_string(min_row) + " bytes";
        return false;
    }
    const std::size_t need = stride * static_cast<std::size_t>(raw.height - 1) + min_row;
    if (raw.bytes < need) {
        error = name + ": buffer has " + std::to_string(raw.bytes) + " bytes, a " +
                std::to_string(raw.width) + "x" + std::to_string(raw.height) + " " +
                std::string(pixel_format_name(raw.format)) + " frame needs " + std::to_string(need);
        return false;
    }
    if (is_zero_copy(raw.format)) {
        // The Y plane comes first in all three layouts: hand it out in place.
        out = cv::Mat(raw.height, raw.width, CV_8UC1, const_cast<std::uint8_t*>(raw.data), stride);
        view = true;
        return true;
    }
    if (out.rows != raw.height || out.cols != raw.width || out.type() != CV_8UC1)
        out.create(raw.height, raw.width, CV_8UC1);
    for (int y = 0; y < raw.height; ++y) {
        const std::uint8_t* row = raw.data + stride * static_cast<std::size_t>(y);
        std::uint8_t* dst = out.ptr<std::uint8_t>(y);
        switch (raw.format) {
            case PixelFormat::y10:
                y10_row_to_luma8(row, raw.width, dst);
                break;
            case PixelFormat::y10p:
                y10p_row_to_luma8(row, raw.width, dst);
                break;
            default:
                yuyv_row_to_luma8(row, raw.width, dst);
                break;
        }
    }
    return true;
}

}  // namespace facecap::hal
