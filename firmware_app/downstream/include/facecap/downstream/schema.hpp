// Packet version 2: a fixed preamble, then fields whose names, offsets, types, units and ranges the take's
// schema states (a JSON text, identified by its CRC-32). The schema travels beside the packets: a schema
// datagram over UDP (take start, every second, on request) and a register block of the unit's Modbus server
// (docs/protocol.md, "Packet version 2").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "facecap/downstream/packet.hpp"

namespace facecap::downstream {

inline constexpr std::uint16_t kSchemaVersion = 1;           // of the JSON text's keys
inline constexpr std::uint32_t kSchemaMagic = 0x46435343;    // "FCSC": a schema datagram
inline constexpr std::uint32_t kSchemaRequest = 0x46435351;  // "FCSQ": a receiver asks for the schema
inline constexpr std::size_t kSchemaHeaderSize = 16;         // datagram: magic, format, 0, id, text bytes
inline constexpr std::size_t kMaxSchemaText = 16384;         // bytes of JSON text at most
inline constexpr std::size_t kV2HeaderSize = 60;             // bytes before the first value
inline constexpr std::size_t kMaxV2Values = (kMaxPacketSize - kV2HeaderSize - 4) / 4;  // 75 float32 values

// Byte offsets of the version-2 header. Only the preamble (magic, version, length, schema_id) and the CRC
// (the last 4 bytes) are fixed for receivers; they read the rest from the schema.
namespace offset2 {
inline constexpr std::size_t magic = 0, version = 4, length = 6, schema_id = 8, unit_id = 12, state = 14,
                             view_id = 15, session_id = 16, frame_seq = 20, mono_ns = 28, real_ns = 36,
                             tc_hours = 44, tc_minutes = 45, tc_seconds = 46, tc_frames = 47, tc_label = 48,
                             tc_flag = 52, tc_drop_frame = 53, iterations = 54, value_count = 56, values = 60;
}  // namespace offset2

// The value slots of a version-2 packet: pose, residual, then the take's AUs, then its blendshapes.
inline constexpr std::size_t kResidualValue = 6;
inline constexpr std::size_t kFirstAuValue = 7;

// What a take's schema describes besides the fixed header.
struct SchemaInfo {
    std::uint16_t unit_id = 0;
    std::string model_name;                     // the bundle's name; "" unknown
    std::string model_crc32;                    // CRC-32 of the bundle file, 8 hex digits; "" unknown
    std::vector<std::string> au_names;          // CANDIDE-3 AU names, in packet order (at most kMaxAus)
    double au_limit = 0;                        // > 0: every AU lies within +-au_limit; 0: no stated range
    std::vector<std::string> blendshape_names;  // ARKit names, in packet order; values 0..1
    std::string projection = "weak_perspective";
    double frame_rate = 0;      // camera frames per second
    std::string timecode_rate;  // "25", "29.97", ...; "" when the take has no timecode
    bool drop_frame = false;
    int image_width = 0, image_height = 0;  // pixels (the range of tx, ty)
    bool smoothing = false;                 // the values are the causal moving average (tracker.smoothing)
};

class PacketSchema {
  public:
    // Throws std::invalid_argument when there are more than kMaxAus AUs or kMaxBlendshapes blendshapes, or
    // a name is empty or longer than 32 bytes.
    explicit PacketSchema(SchemaInfo info);

    const SchemaInfo& info() const { return info_; }
    const std::string& text() const { return text_; }  // the JSON schema
    std::uint32_t id() const { return id_; }           // crc32_ieee(text())
    std::size_t value_count() const { return value_count_; }
    std::size_t packet_size() const { return kV2HeaderSize + 4 * value_count_ + 4; }
    // The schema datagram (docs/protocol.md): magic, format, id, text length, text, CRC-32.
    const std::vector<std::uint8_t>& datagram() const { return datagram_; }
    // The Modbus register block from SCHEMA_ID on (schema_reg): id, packet version and size, text length,
    // the text two bytes per register; registers past the text read 0.
    std::uint16_t schema_register(std::size_t index) const;

  private:
    SchemaInfo info_;
    std::size_t value_count_ = 0;
    std::string text_;
    std::uint32_t id_ = 0;
    std::vector<std::uint8_t> datagram_;
};

// Input registers of the schema block on the unit's Modbus server (version 2 only).
namespace schema_reg {
inline constexpr int kBase = 1000;           // SCHEMA_ID (u32, 0 = none yet)
inline constexpr int kPacketVersion = 1002;  // u16, 2
inline constexpr int kPacketBytes = 1003;    // u16
inline constexpr int kTextBytes = 1004;      // u16
inline constexpr int kText = 1008;           // the JSON text, high byte first, NUL-padded
inline constexpr int kEnd = kText + static_cast<int>(kMaxSchemaText / 2);  // 9200: first register beyond
}  // namespace schema_reg

// Writes the version-2 image of `packet` as `schema` lays it out; returns its size (schema.packet_size()).
// The packet's au_count and blend_count must be the schema's (missing values are sent as 0). No allocation.
std::size_t encode_v2_into(const ParamPacket& packet, const PacketSchema& schema,
                           std::span<std::uint8_t, kMaxPacketSize> out);

// The fixed part every version-2 receiver reads first.
struct PacketPreamble {
    std::uint16_t version = 0;
    std::uint16_t length = 0;  // bytes, CRC included
    std::uint32_t schema_id = 0;
};
// A version-2 preamble whose length is the image's; nullopt for anything else (a version-1 image too).
std::optional<PacketPreamble> read_v2_preamble(std::span<const std::uint8_t> bytes);
// A packet image a sender accepts: 140 bytes (version 1) or a version-2 preamble of its own length.
bool is_packet_image(std::span<const std::uint8_t> bytes);

// Decodes a version-2 image with the unit's own schema (the OSC transport, tests): checks the preamble, the
// schema id, the CRC and the state. On failure nullopt and, with `error`, the reason.
std::optional<ParamPacket> decode_v2(std::span<const std::uint8_t> bytes, const PacketSchema& schema,
                                     std::string* error = nullptr);

// The schemas of the recent takes, by id: published by the tracking thread at a take's start, read by the
// senders and the Modbus server. Thread-safe.
class SchemaRegistry {
  public:
    void publish(std::shared_ptr<const PacketSchema> schema);
    std::shared_ptr<const PacketSchema> find(std::uint32_t id) const;
    std::shared_ptr<const PacketSchema> current() const;  // the latest; null before the first take

  private:
    mutable std::mutex mu_;
    std::array<std::shared_ptr<const PacketSchema>, 4> recent_;  // [0] the latest
};

}  // namespace facecap::downstream
