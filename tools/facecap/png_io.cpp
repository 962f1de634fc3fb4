// PNG frames for the host tools (libspng).
#include "png_io.hpp"

#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <vector>

#include "facecap/hal/image_io.hpp"

#if FACECAP_HAVE_PNG
#include <spng.h>
#endif

namespace facecap::tools {

bool is_png(const std::uint8_t* data, std::size_t size) {
    static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    return size >= 8 && std::memcmp(data, sig, 8) == 0;
}

cv::Mat read_png_luma(const std::filesystem::path& file) {
    std::ifstream f(file, std::ios::binary);
    if (!f) throw hal::ImageError(file.string(), "cannot open");
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                          std::istreambuf_iterator<char>());
    return decode_png_luma(bytes.data(), bytes.size(), file.string());
}

#if FACECAP_HAVE_PNG

bool png_supported() {
    return true;
}

namespace {
struct CtxFree {
    void operator()(spng_ctx* c) const { spng_ctx_free(c); }
};

void check(int rc, const std::string& name, const char* what) {
    if (rc != 0) throw hal::ImageError(name, std::string(what) + ": " + spng_strerror(rc));
}

std::uint8_t scale16(unsigned v) {
    return static_cast<std::uint8_t>((v * 255u + 32767u) / 65535u);
}
std::uint8_t luma(unsigned r, unsigned g, unsigned b) {
    return static_cast<std::uint8_t>((77u * r + 150u * g + 29u * b + 128u) >> 8);
}
}  // namespace

cv::Mat decode_png_luma(const std::uint8_t* data, std::size_t size, const std::string& name) {
    if (!is_png(data, size)) throw hal::ImageError(name, "not a PNG file (bad signature)");
    std::unique_ptr<spng_ctx, CtxFree> ctx(spng_ctx_new(0));
    if (!ctx) throw hal::ImageError(name, "out of memory");
    check(spng_set_png_buffer(ctx.get(), data, size), name, "PNG");
    check(spng_set_image_limits(ctx.get(), 1u << 16, 1u << 16), name, "PNG");
    check(spng_set_chunk_limits(ctx.get(), std::size_t{1} << 26, std::size_t{1} << 26), name, "PNG");
    spng_ihdr ihdr{};
    check(spng_get_ihdr(ctx.get(), &ihdr), name, "PNG header");
    if (static_cast<std::size_t>(ihdr.width) * ihdr.height > hal::kMaxImagePixels)
        throw hal::ImageError(name, "PNG of " + std::to_string(ihdr.width) + "x" +
                                        std::to_string(ihdr.height) + " pixels is too large");
    const bool grey =
        ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE || ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE_ALPHA;
    const bool deep = ihdr.bit_depth == 16;
    // Grey: G8 (depth <= 8, no alpha) or GA8/GA16; colour (palette included): RGB8 or RGBA16.
    int fmt = SPNG_FMT_RGB8;
    if (grey)
        fmt = deep ? SPNG_FMT_GA16
                   : (ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE ? SPNG_FMT_G8 : SPNG_FMT_GA8);
    else if (deep)
        fmt = SPNG_FMT_RGBA16;
    std::size_t bytes = 0;
    check(spng_decoded_image_size(ctx.get(), fmt, &bytes), name, "PNG");
    std::vector<std::uint8_t> buf(bytes);
    check(spng_decode_image(ctx.get(), buf.data(), buf.size(), fmt, 0), name, "PNG data");

    const int w = static_cast<int>(ihdr.width), h = static_cast<int>(ihdr.height);
    cv::Mat out(h, w, CV_8UC1);
    const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    std::uint8_t* dst = out.ptr<std::uint8_t>();
    const std::uint8_t* b8 = buf.data();
    std::vector<std::uint16_t> b16;
    if (deep) {
        b16.resize(buf.size() / 2);
        std::memcpy(b16.data(), buf.data(), b16.size() * 2);  // host-endian samples
    }
    for (std::size_t i = 0; i < n; ++i) {
        switch (fmt) {
            case SPNG_FMT_G8:
                dst[i] = b8[i];
                break;
            case SPNG_FMT_GA8:
                dst[i] = b8[2 * i];
                break;
            case SPNG_FMT_GA16:
                dst[i] = scale16(b16[2 * i]);
                break;
            case SPNG_FMT_RGB8:
                dst[i] = luma(b8[3 * i], b8[3 * i + 1], b8[3 * i + 2]);
                break;
            default:
                dst[i] = luma(scale16(b16[4 * i]), scale16(b16[4 * i + 1]), scale16(b16[4 * i + 2]));
                break;
        }
    }
    return out;
}

#else

bool png_supported() {
    return false;
}

cv::Mat decode_png_luma(const std::uint8_t*, std::size_t, const std::string& name) {
    throw hal::ImageError(name,
                          "PNG input is not built into this facecap (a host build with libspng-dev has it)");
}

#endif

}  // namespace facecap::tools
