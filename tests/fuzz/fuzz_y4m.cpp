// libFuzzer target: the Y4M reader (header, FRAME markers, planes), reading every frame, and a rewind.
#include "facecap/hal/image_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto path = facecap::fuzz::write_file("in.y4m", facecap::fuzz::as_text(data, size));
    try {
        facecap::hal::Y4mReader r(path);
        cv::Mat luma;
        for (int pass = 0; pass < 2; ++pass) {
            int frames = 0;
            while (frames < 64 && r.read(luma)) ++frames;
            r.rewind();
        }
    } catch (const facecap::hal::ImageError&) {
    }
    return 0;
}
