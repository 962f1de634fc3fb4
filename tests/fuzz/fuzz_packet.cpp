// libFuzzer target: the parameter packet decoder (UDP datagram / Modbus register image). The CRC would stop
// almost every mutation, so a 140-byte input gets its CRC fixed first unless its last byte is odd. Every
// refusal must say why; every accepted packet re-encodes to an image that decodes to the same packet.
#include <cstdlib>

#include "facecap/downstream/internal/big_endian.hpp"
#include "facecap/downstream/packet.hpp"
#include "fuzz_util.hpp"

namespace ds = facecap::downstream;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    if (size == ds::kPacketSize && (data[size - 1] & 1) == 0)
        ds::internal::store_be<std::uint32_t>(bytes.data() + ds::offset::crc,
                                              ds::crc32_ieee(bytes.data(), ds::offset::crc));
    std::string error;
    const auto p = ds::decode(bytes, &error);
    if (!p) {
        if (error.empty()) std::abort();
        return 0;
    }
    const auto image = ds::encode(*p);
    const auto again = ds::decode(image);
    if (!again || ds::encode(*again) != image) std::abort();  // (bytes: NaN != NaN as floats)
    return 0;
}
