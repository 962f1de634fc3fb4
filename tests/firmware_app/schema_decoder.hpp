// A receiver's decoder of packet version 2, written from docs/protocol.md (not from the unit's encoder): the
// schema datagram's JSON text names every field with its offset and type, and the packets are read through
// it. Only the preamble (magic, version, length, schema_id at bytes 0..11) and the CRC (the last 4 bytes)
// are fixed. Version-1 packets go to the unit's own v1 decoder (their layout is fixed by definition).
#pragma once

#include <nlohmann/json.hpp>

#include <bit>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "facecap/downstream/packet.hpp"

namespace facecap::test {

namespace schema_detail {
inline std::uint64_t be(std::span<const std::uint8_t> b, std::size_t at, std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v = (v << 8) | b[at + i];
    return v;
}
inline std::size_t type_size(const std::string& type) {
    if (type == "u8") return 1;
    if (type == "u16") return 2;
    if (type == "u32" || type == "f32") return 4;
    if (type == "u64" || type == "i64") return 8;
    return 0;
}
}  // namespace schema_detail

struct SchemaField {
    std::string name, type, group, unit;
    std::size_t offset = 0;
};

struct ReceivedSchema {
    std::uint32_t id = 0;
    std::string text;
    nlohmann::json json;
    std::size_t packet_bytes = 0;
    std::vector<SchemaField> fields;
};

// A packet read through its schema: integer fields (u8..u64, i64) and float32 fields by name, and the AU and
// blendshape groups in packet order.
struct ReceivedPacket {
    std::uint32_t schema_id = 0;
    std::map<std::string, std::int64_t> ints;  // u64 values above 2^63 do not occur (frame_seq)
    std::map<std::string, float> floats;
    std::vector<std::pair<std::string, float>> aus, blendshapes;
};

// The schema datagram: "FCSC", format 1, 0, schema id, text length, text, CRC-32 of everything before it.
inline std::optional<ReceivedSchema> decode_schema_datagram(std::span<const std::uint8_t> d,
                                                            std::string* error) {
    using schema_detail::be;
    auto fail = [&](const std::string& why) {
        if (error) *error = why;
        return std::nullopt;
    };
    if (d.size() < 20 || be(d, 0, 4) != 0x46435343) return fail("not a schema datagram");
    if (be(d, 4, 2) != 1) return fail("schema format " + std::to_string(be(d, 4, 2)));
    const std::size_t size = be(d, 12, 4);
    if (d.size() != 16 + size + 4) return fail("schema datagram length");
    if (be(d, 16 + size, 4) != downstream::crc32_ieee(d.first(16 + size))) return fail("schema datagram CRC");
    ReceivedSchema s;
    s.id = static_cast<std::uint32_t>(be(d, 8, 4));
    s.text.assign(d.begin() + 16, d.begin() + 16 + static_cast<std::ptrdiff_t>(size));
    if (downstream::crc32_ieee(s.text.data(), s.text.size()) != s.id)
        return fail("schema id is not its text's CRC");
    s.json = nlohmann::json::parse(s.text, nullptr, false);
    if (s.json.is_discarded()) return fail("schema text is not JSON");
    s.packet_bytes = s.json.at("packet_bytes").get<std::size_t>();
    for (const auto& f : s.json.at("fields"))
        s.fields.push_back(
            {f.at("name"), f.at("type"), f.at("group"), f.at("unit"), f.at("offset").get<std::size_t>()});
    return s;
}

inline std::optional<ReceivedPacket> decode_through(const ReceivedSchema& s, std::span<const std::uint8_t> b,
                                                    std::string* error) {
    using schema_detail::be;
    auto fail = [&](const std::string& why) {
        if (error) *error = why;
        return std::nullopt;
    };
    if (b.size() < 16 || be(b, 0, 4) != 0x46434150 || be(b, 4, 2) != 2) return fail("not a version-2 packet");
    if (be(b, 6, 2) != b.size() || b.size() != s.packet_bytes)
        return fail("length differs from the schema's");
    if (be(b, 8, 4) != s.id) return fail("packet of another schema");
    if (be(b, b.size() - 4, 4) != downstream::crc32_ieee(b.first(b.size() - 4))) return fail("CRC mismatch");
    ReceivedPacket p;
    p.schema_id = s.id;
    for (const SchemaField& f : s.fields) {
        const std::size_t n = schema_detail::type_size(f.type);
        if (n == 0 || f.offset + n > b.size()) return fail("field " + f.name + " outside the packet");
        const std::uint64_t raw = be(b, f.offset, n);
        if (f.type == "f32") {
            const float v = std::bit_cast<float>(static_cast<std::uint32_t>(raw));
            p.floats[f.name] = v;
            if (f.group == "au") p.aus.emplace_back(f.name, v);
            if (f.group == "blendshape") p.blendshapes.emplace_back(f.name, v);
        } else {
            p.ints[f.name] = static_cast<std::int64_t>(raw);
        }
    }
    return p;
}

// The fields of a ParamPacket, looked up by their documented names.
inline downstream::ParamPacket to_param_packet(const ReceivedPacket& r) {
    downstream::ParamPacket p;
    auto i = [&](const char* n) { return r.ints.at(n); };
    auto f = [&](const char* n) { return r.floats.at(n); };
    p.version = static_cast<std::uint16_t>(i("version"));
    p.unit_id = static_cast<std::uint16_t>(i("unit_id"));
    p.session_id = static_cast<std::uint32_t>(i("session_id"));
    p.frame_seq = static_cast<std::uint64_t>(i("frame_seq"));
    p.mono_ns = i("mono_ns");
    p.real_ns = i("real_ns");
    p.state = static_cast<downstream::FrameState>(i("state"));
    p.view_id = static_cast<std::uint8_t>(i("view_id"));
    p.rx = f("rx"), p.ry = f("ry"), p.rz = f("rz"), p.scale = f("scale"), p.tx = f("tx"), p.ty = f("ty");
    p.residual = f("residual");
    p.iterations = static_cast<std::uint16_t>(i("iterations"));
    p.au_count = static_cast<std::uint8_t>(r.aus.size());
    for (std::size_t k = 0; k < r.aus.size() && k < p.au.size(); ++k) p.au[k] = r.aus[k].second;
    p.blend_count = static_cast<std::uint8_t>(r.blendshapes.size());
    for (std::size_t k = 0; k < r.blendshapes.size() && k < p.blend.size(); ++k)
        p.blend[k] = r.blendshapes[k].second;
    p.tc_hours = static_cast<std::uint8_t>(i("tc_hours"));
    p.tc_minutes = static_cast<std::uint8_t>(i("tc_minutes"));
    p.tc_seconds = static_cast<std::uint8_t>(i("tc_seconds"));
    p.tc_frames = static_cast<std::uint8_t>(i("tc_frames"));
    p.tc_label = static_cast<std::uint32_t>(i("tc_label"));
    p.tc_flag = static_cast<std::uint8_t>(i("tc_flag"));
    p.tc_drop_frame = i("tc_drop_frame") != 0;
    return p;
}

// What a receiver keeps: the schemas seen so far. decode() reads a version-1 packet with the v1 decoder and a
// version-2 packet through its schema (none seen yet: nullopt, "unknown schema").
class SchemaBook {
  public:
    // True when `d` was a schema datagram (kept).
    bool add(std::span<const std::uint8_t> d) {
        if (d.size() < 4 || schema_detail::be(d, 0, 4) != 0x46435343) return false;
        std::string error;
        if (auto s = decode_schema_datagram(d, &error)) schemas_[s->id] = std::move(*s);
        return true;
    }
    std::optional<downstream::ParamPacket> decode(std::span<const std::uint8_t> b,
                                                  std::string* error = nullptr) const {
        if (b.size() >= 6 && schema_detail::be(b, 4, 2) == 1) return downstream::decode(b, error);
        if (b.size() < 12) return std::nullopt;
        const auto it = schemas_.find(static_cast<std::uint32_t>(schema_detail::be(b, 8, 4)));
        if (it == schemas_.end()) {
            if (error) *error = "unknown schema";
            return std::nullopt;
        }
        const auto r = decode_through(it->second, b, error);
        if (!r) return std::nullopt;
        return to_param_packet(*r);
    }
    const std::map<std::uint32_t, ReceivedSchema>& schemas() const { return schemas_; }

  private:
    std::map<std::uint32_t, ReceivedSchema> schemas_;
};

}  // namespace facecap::test
