// libFuzzer target: the GSA parameter-file parser (parse_gsa). Only InputError may escape.
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/gsa.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        (void)facecap::tracker::parse_gsa(facecap::fuzz::as_text(data, size), "fuzz.gsa");
    } catch (const facecap::tracker::InputError&) {
    }
    return 0;
}
