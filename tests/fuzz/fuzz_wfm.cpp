// libFuzzer target: the CANDIDE-3 .wfm parser (CandideModel::parse). Only InputError may escape.
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/error.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        const auto m = facecap::tracker::CandideModel::parse(facecap::fuzz::as_text(data, size), "fuzz.wfm");
        (void)m.vertex_count();
    } catch (const facecap::tracker::InputError&) {
    }
    return 0;
}
