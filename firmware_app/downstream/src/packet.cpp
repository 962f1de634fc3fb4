// ParamPacket encoding, decoding and the zlib-compatible CRC-32.
#include "facecap/downstream/packet.hpp"

#include <algorithm>
#include <cstdio>

#include "facecap/downstream/internal/big_endian.hpp"

namespace facecap::downstream {

using internal::load_be;
using internal::load_f32_be;
using internal::store_be;
using internal::store_f32_be;

namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
    std::array<std::uint32_t, 256> table{};
    for (std::uint32_t n = 0; n < 256; ++n) {
        std::uint32_t c = n;
        for (int k = 0; k < 8; ++k) c = (c & 1U) ? (0xEDB88320U ^ (c >> 1)) : (c >> 1);
        table[n] = c;
    }
    return table;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

void set_error(std::string* error, const char* format, unsigned long long a = 0, unsigned long long b = 0) {
    if (!error) return;
    char buffer[160];
    std::snprintf(buffer, sizeof buffer, format, a, b);
    *error = buffer;
}

}  // namespace

std::uint32_t crc32_ieee(const void* data, std::size_t size, std::uint32_t crc) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    std::uint32_t c = crc ^ 0xFFFFFFFFU;
    for (std::size_t i = 0; i < size; ++i) c = kCrcTable[(c ^ p[i]) & 0xFFU] ^ (c >> 8);
    return c ^ 0xFFFFFFFFU;
}

std::uint32_t crc32_ieee(std::span<const std::uint8_t> bytes, std::uint32_t crc) {
    return crc32_ieee(bytes.data(), bytes.size(), crc);
}

void encode_into(const ParamPacket& packet, std::span<std::uint8_t, kPacketSize> out) {
    std::uint8_t* p = out.data();
    std::fill(out.begin(), out.end(), std::uint8_t{0});  // reserved bytes and unused AU slots are 0
    store_be<std::uint32_t>(p + offset::magic, kPacketMagic);
    store_be<std::uint16_t>(p + offset::version, kPacketVersion);
    store_be<std::uint16_t>(p + offset::unit_id, packet.unit_id);
    store_be<std::uint32_t>(p + offset::session_id, packet.session_id);
    store_be<std::uint64_t>(p + offset::frame_seq, packet.frame_seq);
    store_be<std::uint64_t>(p + offset::mono_ns, static_cast<std::uint64_t>(packet.mono_ns));
    store_be<std::uint64_t>(p + offset::real_ns, static_cast<std::uint64_t>(packet.real_ns));
    p[offset::state] = static_cast<std::uint8_t>(packet.state);
    p[offset::view_id] = packet.view_id;
    const float pose[6] = {packet.rx, packet.ry, packet.rz, packet.scale, packet.tx, packet.ty};
    for (int i = 0; i < 6; ++i) store_f32_be(p + offset::rx + 4 * i, pose[i]);
    const std::size_t au_count = std::min<std::size_t>(packet.au_count, kMaxAus);
    p[offset::au_count] = static_cast<std::uint8_t>(au_count);
    for (std::size_t i = 0; i < au_count; ++i) store_f32_be(p + offset::au + 4 * i, packet.au[i]);
    store_f32_be(p + offset::residual, packet.residual);
    store_be<std::uint16_t>(p + offset::iterations, packet.iterations);
    store_be<std::uint32_t>(p + offset::crc, crc32_ieee(p, offset::crc));
}

std::vector<std::uint8_t> encode(const ParamPacket& packet) {
    std::vector<std::uint8_t> bytes(kPacketSize);
    encode_into(packet, std::span<std::uint8_t, kPacketSize>(bytes.data(), kPacketSize));
    return bytes;
}

std::optional<ParamPacket> decode(std::span<const std::uint8_t> bytes, std::string* error) {
    if (bytes.size() != kPacketSize) {
        set_error(error, "packet is %llu bytes, expected %llu", bytes.size(), kPacketSize);
        return std::nullopt;
    }
    const std::uint8_t* p = bytes.data();
    const auto magic = load_be<std::uint32_t>(p + offset::magic);
    if (magic != kPacketMagic) {
        set_error(error, "bad magic 0x%08llx, expected 0x%08llx", magic, kPacketMagic);
        return std::nullopt;
    }
    const auto version = load_be<std::uint16_t>(p + offset::version);
    if (version != kPacketVersion) {
        set_error(error, "unsupported packet version %llu (this decoder reads version %llu)", version,
                  kPacketVersion);
        return std::nullopt;
    }
    const auto stored_crc = load_be<std::uint32_t>(p + offset::crc);
    const auto computed_crc = crc32_ieee(p, offset::crc);
    if (stored_crc != computed_crc) {
        set_error(error, "CRC mismatch: packet says 0x%08llx, bytes give 0x%08llx", stored_crc, computed_crc);
        return std::nullopt;
    }
    ParamPacket packet;
    packet.au_count = p[offset::au_count];
    if (packet.au_count > kMaxAus) {
        set_error(error, "au_count %llu exceeds the maximum %llu", packet.au_count, kMaxAus);
        return std::nullopt;
    }
    if (!frame_state_from(p[offset::state], packet.state, kLastPacketState)) {
        set_error(error, "unknown frame state %llu", p[offset::state]);
        return std::nullopt;
    }
    packet.version = version;
    packet.unit_id = load_be<std::uint16_t>(p + offset::unit_id);
    packet.session_id = load_be<std::uint32_t>(p + offset::session_id);
    packet.frame_seq = load_be<std::uint64_t>(p + offset::frame_seq);
    packet.mono_ns = static_cast<std::int64_t>(load_be<std::uint64_t>(p + offset::mono_ns));
    packet.real_ns = static_cast<std::int64_t>(load_be<std::uint64_t>(p + offset::real_ns));
    packet.view_id = p[offset::view_id];
    packet.rx = load_f32_be(p + offset::rx);
    packet.ry = load_f32_be(p + offset::ry);
    packet.rz = load_f32_be(p + offset::rz);
    packet.scale = load_f32_be(p + offset::scale);
    packet.tx = load_f32_be(p + offset::tx);
    packet.ty = load_f32_be(p + offset::ty);
    for (std::size_t i = 0; i < packet.au_count; ++i) packet.au[i] = load_f32_be(p + offset::au + 4 * i);
    packet.residual = load_f32_be(p + offset::residual);
    packet.iterations = load_be<std::uint16_t>(p + offset::iterations);
    return packet;
}

std::vector<std::uint16_t> to_registers(std::span<const std::uint8_t> bytes) {
    std::vector<std::uint16_t> registers((bytes.size() + 1) / 2, 0);
    for (std::size_t i = 0; i < bytes.size(); ++i)
        registers[i / 2] = static_cast<std::uint16_t>(registers[i / 2] | (bytes[i] << ((i % 2) ? 0 : 8)));
    return registers;
}

std::vector<std::uint8_t> from_registers(std::span<const std::uint16_t> registers) {
    std::vector<std::uint8_t> bytes(registers.size() * 2);
    for (std::size_t i = 0; i < registers.size(); ++i)
        store_be<std::uint16_t>(bytes.data() + 2 * i, registers[i]);
    return bytes;
}

}  // namespace facecap::downstream
