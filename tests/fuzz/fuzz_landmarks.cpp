// libFuzzer target: the landmark readers (.pts, .asf) and the image-range check the tools apply.
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/landmark_check.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "fuzz_util.hpp"

namespace ft = facecap::tracker;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::string_view text = facecap::fuzz::as_text(data + 1, size - 1);
    try {
        ft::Landmarks lm;
        switch (data[0] % 3) {
            case 0:
                lm = ft::parse_pts(text, "fuzz.pts");
                break;
            case 1:
                lm = ft::parse_pts(text, "fuzz.pts", ft::Markup::Ibug68);
                break;
            default:
                lm = ft::parse_asf(text, "fuzz.asf", 640, 480);
                break;
        }
        ft::check_landmarks(lm, "fuzz", 640, 480);
    } catch (const ft::InputError&) {
    }
    return 0;
}
