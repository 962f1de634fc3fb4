// libFuzzer target: image decoding from memory (libjpeg-turbo JPEG, and the PGM/PPM/PNG path of decode_luma).
#include "facecap/hal/image_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        (void)facecap::hal::decode_jpeg_luma(data, size, "fuzz.jpg");
    } catch (const facecap::hal::ImageError&) {
    }
    try {
        (void)facecap::hal::decode_luma(data, size, "fuzz.img");
    } catch (const facecap::hal::ImageError&) {
    }
    return 0;
}
