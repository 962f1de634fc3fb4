// libFuzzer target: the model bundle (.fcm) reader (parse_bundle: header, CRC, payload, embedded .wfm).
// The CRC would stop almost every mutation at the header, so a mutated payload gets its CRC fixed first
// unless the input's last byte is odd (then the raw bytes, CRC check included, are parsed as they are).
#include <zlib.h>

#include <cstring>

#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/error.hpp"
#include "fuzz_util.hpp"

namespace {
constexpr std::size_t kHeader = 20;  // magic u32, version u32, payload size u64, crc u32 (bundle.cpp)
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    if (size > kHeader && (data[size - 1] & 1) == 0) {
        const std::uint64_t payload = size - kHeader;
        std::memcpy(bytes.data() + 8, &payload, 8);
        const auto crc =
            static_cast<std::uint32_t>(crc32(0L, bytes.data() + kHeader, static_cast<uInt>(payload)));
        std::memcpy(bytes.data() + 16, &crc, 4);
    }
    try {
        (void)facecap::tracker::parse_bundle(bytes, "fuzz.fcm");
    } catch (const facecap::tracker::InputError&) {
    }
    return 0;
}
