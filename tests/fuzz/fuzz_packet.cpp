// libFuzzer target: the parameter packet decoders (UDP datagram / Modbus register image), version 1 and
// version 2 (through a fixed schema of 6 AUs and 3 blendshapes). The CRC would stop almost every mutation, so
// a 140-byte input (or one of the schema's length: its preamble too) gets its CRC fixed first unless its last
// byte is odd. Every refusal must say why; every accepted packet re-encodes to an image that decodes to the
// same packet.
#include <cstdlib>

#include "facecap/downstream/internal/big_endian.hpp"
#include "facecap/downstream/packet.hpp"
#include "facecap/downstream/schema.hpp"
#include "fuzz_util.hpp"

namespace ds = facecap::downstream;

namespace {

const ds::PacketSchema& schema() {
    static const ds::PacketSchema s([] {
        ds::SchemaInfo i;
        i.au_names = {"AUV11", "AUV2", "AUV14", "AUV0", "AUV3", "AUV5"};
        i.blendshape_names = {"jawOpen", "mouthSmileLeft", "mouthSmileRight"};
        return i;
    }());
    return s;
}

void version2(std::vector<std::uint8_t> bytes) {
    const ds::PacketSchema& s = schema();
    if (bytes.size() == s.packet_size() && (bytes.back() & 1) == 0) {
        ds::internal::store_be<std::uint32_t>(bytes.data(),
                                              ds::kPacketMagic);  // the preamble, as a unit sends it
        ds::internal::store_be<std::uint16_t>(bytes.data() + ds::offset2::version, ds::kPacketVersion2);
        ds::internal::store_be<std::uint16_t>(bytes.data() + ds::offset2::length,
                                              static_cast<std::uint16_t>(bytes.size()));
        ds::internal::store_be<std::uint32_t>(bytes.data() + ds::offset2::schema_id, s.id());
        ds::internal::store_be<std::uint32_t>(bytes.data() + bytes.size() - 4,
                                              ds::crc32_ieee(bytes.data(), bytes.size() - 4));
    }
    std::string error;
    const auto p = ds::decode_v2(bytes, s, &error);
    if (!p) {
        if (error.empty()) std::abort();
        return;
    }
    std::array<std::uint8_t, ds::kMaxPacketSize> image{};
    const std::size_t n = ds::encode_v2_into(*p, s, image);
    const auto again = ds::decode_v2(std::span<const std::uint8_t>(image.data(), n), s);
    std::array<std::uint8_t, ds::kMaxPacketSize> image2{};
    if (!again || ds::encode_v2_into(*again, s, image2) != n || image != image2) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    version2(bytes);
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
