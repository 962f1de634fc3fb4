// libFuzzer target: the blendshape calibration file (parse_blend_calibration) and SMPTE timecode text
// (parse_timecode at every rate). Only InputError may escape the first; the second returns its refusal.
#include <string>

#include "facecap/timecode.hpp"
#include "facecap/tracker/blendshapes.hpp"
#include "facecap/tracker/error.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text = facecap::fuzz::as_text(data, size);
    try {
        const auto c = facecap::tracker::parse_blend_calibration(text, "fuzz.blend");
        const std::vector<std::string> units = {"AUV11", "AUV14", "AUV6", "FAP19_close_t_l_eyelid",
                                                "FAP20_close_t_r_eyelid"};
        const facecap::tracker::BlendshapeMapper mapper(units, c);
        std::vector<float> out(mapper.size());
        const float values[5] = {0.5f, -0.25f, 1e30f, -1e30f, 0.0f};
        mapper.map(values, out);
        for (float v : out)
            if (!(v >= 0.0f && v <= 1.0f)) __builtin_trap();  // weights are 0..1 whatever the calibration
    } catch (const facecap::tracker::InputError&) {
    }
    for (const char* rate : {"25", "29.97", "59.94"}) {
        const auto r = facecap::parse_timecode_rate(rate);
        const auto tc = facecap::parse_timecode(text.substr(0, 16), *r);
        if (tc && facecap::to_string(*tc) != text.substr(0, 11)) __builtin_trap();  // read back as written
    }
    return 0;
}
