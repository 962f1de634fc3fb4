// ParamPacket: the per-frame parameter packet and its single big-endian byte image (see docs/protocol.md).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "facecap/frame_state.hpp"

namespace facecap::downstream {

// The packet's state byte: Tracking..Dropped (kLastPacketState).
using facecap::FrameState;

inline constexpr std::size_t kMaxAus = 16;
inline constexpr std::uint32_t kPacketMagic = 0x46434150;  // "FCAP"
inline constexpr std::uint16_t kPacketVersion = 1;
inline constexpr std::size_t kPacketSize = 140;                   // bytes, CRC included
inline constexpr std::size_t kPacketRegisters = kPacketSize / 2;  // 16-bit Modbus registers
// Packet version 2 (schema.hpp): 64 bytes + 4 per value (pose, residual, up to 16 AUs and 52 blendshapes).
inline constexpr std::uint16_t kPacketVersion2 = 2;
inline constexpr std::size_t kMaxBlendshapes = 52;  // ARKit's set; the schema says how many are sent
inline constexpr std::size_t kMaxPacketSize = 64 + 4 * (7 + kMaxAus + kMaxBlendshapes);  // 364 bytes

// Byte offsets of the fields in the image (docs/protocol.md, "Packet layout").
namespace offset {
inline constexpr std::size_t magic = 0, version = 4, unit_id = 6, session_id = 8, frame_seq = 12,
                             mono_ns = 20, real_ns = 28, state = 36, view_id = 37, rx = 38, ry = 42, rz = 46,
                             scale = 50, tx = 54, ty = 58, au_count = 62, au = 64, residual = 128,
                             iterations = 132, crc = 136;
}  // namespace offset

// Angles in degrees, scale in pixels per model unit, tx/ty in image pixels (tracker conventions).
struct ParamPacket {
    std::uint16_t version = kPacketVersion;
    std::uint16_t unit_id = 0;
    std::uint32_t session_id = 0;
    std::uint64_t frame_seq = 0;
    std::int64_t mono_ns = 0;  // capture time, CLOCK_MONOTONIC
    std::int64_t real_ns = 0;  // capture time, CLOCK_REALTIME (PTP/NTP disciplined on the unit)
    FrameState state = FrameState::Lost;
    std::uint8_t view_id = 0;
    float rx = 0, ry = 0, rz = 0, scale = 0, tx = 0, ty = 0;
    std::uint8_t au_count = 0;  // values au[0..au_count) are meaningful, the rest are sent as 0
    std::array<float, kMaxAus> au{};
    float residual = 0;
    std::uint16_t iterations = 0;
    // Version 2 only (version 1 has no room for them and leaves them out).
    std::uint8_t tc_hours = 0, tc_minutes = 0, tc_seconds = 0, tc_frames = 0;  // SMPTE timecode of the frame
    std::uint32_t tc_label = 0;    // frames since 00:00:00:00 at the timecode rate
    std::uint8_t tc_flag = 0;      // 0 ok, 1 repeated, 2 skipped (facecap::TimecodeFlag)
    bool tc_drop_frame = false;    // 29.97 / 59.94 drop-frame counting
    std::uint8_t blend_count = 0;  // values blend[0..blend_count) are meaningful (the schema's names)
    std::array<float, kMaxBlendshapes> blend{};

    bool operator==(const ParamPacket&) const = default;
};

// CRC-32/IEEE exactly as zlib's crc32(): reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF.
// Pass a previous result as `crc` to continue over more bytes (crc32_ieee(b, crc32_ieee(a)) == crc of a+b).
std::uint32_t crc32_ieee(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0);
std::uint32_t crc32_ieee(const void* data, std::size_t size, std::uint32_t crc = 0);

// Writes the kPacketSize-byte image into `out` (no allocation). au_count above kMaxAus is sent as kMaxAus;
// version is always written as kPacketVersion.
void encode_into(const ParamPacket& packet, std::span<std::uint8_t, kPacketSize> out);
std::vector<std::uint8_t> encode(const ParamPacket& packet);

// Checks size, magic, version, CRC, au_count <= kMaxAus and state <= Dropped; on failure returns nullopt
// and, if `error` is given, says what is wrong.
std::optional<ParamPacket> decode(std::span<const std::uint8_t> bytes, std::string* error = nullptr);

// The image as Modbus register words (register i = bytes 2i (high) and 2i+1 (low)) and back.
std::vector<std::uint16_t> to_registers(std::span<const std::uint8_t> bytes);
std::vector<std::uint8_t> from_registers(std::span<const std::uint16_t> registers);

}  // namespace facecap::downstream
