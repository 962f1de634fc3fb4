// Packet version 2: the schema text, its datagram and register block, the encoder and the unit's decoder.
#include "facecap/downstream/schema.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "facecap/downstream/internal/big_endian.hpp"
#include "facecap/downstream/internal/json_text.hpp"

namespace facecap::downstream {

using internal::load_be;
using internal::load_f32_be;
using internal::store_be;
using internal::store_f32_be;

namespace {

void put_string(std::string& out, std::string_view s) {
    internal::append_json_string(out, s);
}

void put_number(std::string& out, double v) {
    if (!std::isfinite(v)) {
        out += "null";
        return;
    }
    char buffer[40];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
    out.append(buffer, r.ptr);
}

// One entry of "fields". min/max NaN: no stated bound (null).
struct Field {
    std::string name;
    std::size_t offset;
    const char* type;
    const char* unit;
    double min, max;
    const char* group;
    const char* meaning;
};

constexpr double kNone = std::numeric_limits<double>::quiet_NaN();

void put_field(std::string& out, const Field& f) {
    out += "{\"name\":";
    put_string(out, f.name);
    out += ",\"offset\":" + std::to_string(f.offset) + ",\"type\":\"" + f.type + "\",\"unit\":\"" + f.unit +
           "\",\"min\":";
    put_number(out, f.min);
    out += ",\"max\":";
    put_number(out, f.max);
    out += ",\"group\":\"" + std::string(f.group) + "\",\"meaning\":";
    put_string(out, f.meaning);
    out += '}';
}

// The header fields after the preamble, in byte order (docs/protocol.md, "Packet version 2").
std::vector<Field> header_fields() {
    using namespace offset2;
    return {
        {"magic", magic, "u32", "", kNone, kNone, "header", "0x46434150, ASCII FCAP"},
        {"version", version, "u16", "", 2, 2, "header", "packet version"},
        {"length", length, "u16", "byte", kNone, kNone, "header", "packet bytes, CRC included"},
        {"schema_id", schema_id, "u32", "", kNone, kNone, "header", "CRC-32 of this schema's text"},
        {"unit_id", unit_id, "u16", "", 0, 65535, "header", "capture unit number"},
        {"state", state, "u8", "", 0, 3, "header", "0 tracking, 1 lost, 2 recovering, 3 dropped"},
        {"view_id", view_id, "u8", "", 0, 255, "header", "face model view (0 frontal)"},
        {"session_id", session_id, "u32", "", kNone, kNone, "header", "take number, new per start"},
        {"frame_seq", frame_seq, "u64", "frame", kNone, kNone, "header", "camera frame sequence number"},
        {"mono_ns", mono_ns, "i64", "ns", kNone, kNone, "time", "capture time, CLOCK_MONOTONIC"},
        {"real_ns", real_ns, "i64", "ns", kNone, kNone, "time",
         "capture time, CLOCK_REALTIME (UTC since 1970)"},
        {"tc_hours", tc_hours, "u8", "h", 0, 23, "timecode", "SMPTE timecode hours"},
        {"tc_minutes", tc_minutes, "u8", "min", 0, 59, "timecode", "SMPTE timecode minutes"},
        {"tc_seconds", tc_seconds, "u8", "s", 0, 59, "timecode", "SMPTE timecode seconds"},
        {"tc_frames", tc_frames, "u8", "frame", 0, 59, "timecode", "SMPTE timecode frames"},
        {"tc_label", tc_label, "u32", "frame", kNone, kNone, "timecode", "frames since 00:00:00:00"},
        {"tc_flag", tc_flag, "u8", "", 0, 2, "timecode", "0 ok, 1 repeated, 2 skipped"},
        {"tc_drop_frame", tc_drop_frame, "u8", "", 0, 1, "timecode", "1: drop-frame counting"},
        {"iterations", iterations, "u16", "", 0, 65535, "tracker", "tracker iterations spent on the frame"},
        {"value_count", value_count, "u16", "", kNone, kNone, "header", "float32 values from byte 60"},
    };
}

std::vector<Field> value_fields(const SchemaInfo& in) {
    const double w = in.image_width > 0 ? in.image_width : kNone,
                 h = in.image_height > 0 ? in.image_height : kNone;
    const double lim = in.au_limit > 0 ? in.au_limit : kNone;
    auto at = [](std::size_t k) { return offset2::values + 4 * k; };
    std::vector<Field> f = {
        {"rx", at(0), "f32", "deg", -180, 180, "pose", "+rx: the head nods down"},
        {"ry", at(1), "f32", "deg", -180, 180, "pose", "+ry: subject turns to their own left"},
        {"rz", at(2), "f32", "deg", -180, 180, "pose", "+rz: face turns counter-clockwise in the image"},
        {"scale", at(3), "f32", "px/unit", 0, kNone, "pose", "image pixels per CANDIDE-3 model unit"},
        {"tx", at(4), "f32", "px", 0, w, "pose", "image x of the model origin, (0,0) top-left pixel centre"},
        {"ty", at(5), "f32", "px", 0, h, "pose", "image y of the model origin, y down"},
        {"residual", at(kResidualValue), "f32", "", 0, kNone, "tracker",
         "texture error after the last iteration"},
    };
    std::size_t k = kFirstAuValue;
    for (const auto& n : in.au_names)
        f.push_back({n, at(k++), "f32", "model", -lim, lim, "au", "CANDIDE-3 animation unit value"});
    for (const auto& n : in.blendshape_names)
        f.push_back({n, at(k++), "f32", "1", 0, 1, "blendshape", "ARKit blendshape weight"});
    return f;
}

std::string schema_text(const SchemaInfo& in, std::size_t packet_size) {
    std::string t = "{\"schema_version\":" + std::to_string(kSchemaVersion) +
                    ",\"packet_version\":2,\"packet_bytes\":" + std::to_string(packet_size) +
                    ",\"byte_order\":\"big-endian\",\"unit_id\":" + std::to_string(in.unit_id) +
                    ",\"model\":{\"name\":";
    put_string(t, in.model_name);
    t += ",\"crc32\":";
    put_string(t, in.model_crc32);
    t += ",\"au_set\":\"CANDIDE-3\",\"au_count\":" + std::to_string(in.au_names.size()) +
         "},\"blendshapes\":{\"set\":\"ARKit\",\"count\":" + std::to_string(in.blendshape_names.size()) +
         "},\"projection\":";
    put_string(t, in.projection);
    t += ",\"image\":{\"width\":" + std::to_string(in.image_width) +
         ",\"height\":" + std::to_string(in.image_height) + "},\"frame_rate\":";
    put_number(t, in.frame_rate);
    t += ",\"timecode\":{\"rate\":";
    put_string(t, in.timecode_rate);
    t += std::string(",\"drop_frame\":") + (in.drop_frame ? "true" : "false") + "},\"smoothing\":\"" +
         (in.smoothing ? "causal" : "none") + "\",\"fields\":[";
    bool first = true;
    auto add = [&](const Field& f) {
        if (!first) t += ',';
        first = false;
        put_field(t, f);
    };
    for (const Field& f : header_fields()) add(f);
    for (const Field& f : value_fields(in)) add(f);
    add({"crc32", packet_size - 4, "u32", "", kNone, kNone, "header", "CRC-32/IEEE of every byte before it"});
    return t + "]}";
}

void check_names(const std::vector<std::string>& names, const char* what) {
    for (const auto& n : names)
        if (n.empty() || n.size() > 32)
            throw std::invalid_argument(std::string("packet schema: ") + what + " name '" + n +
                                        "' must be 1..32 bytes");
}

}  // namespace

PacketSchema::PacketSchema(SchemaInfo info) : info_(std::move(info)) {
    check_names(info_.au_names, "AU");
    check_names(info_.blendshape_names, "blendshape");
    if (info_.au_names.size() > kMaxAus || info_.blendshape_names.size() > kMaxBlendshapes)
        throw std::invalid_argument("packet schema: " + std::to_string(info_.au_names.size()) + " AUs and " +
                                    std::to_string(info_.blendshape_names.size()) + " blendshapes exceed " +
                                    std::to_string(kMaxAus) + " / " + std::to_string(kMaxBlendshapes));
    value_count_ = kFirstAuValue + info_.au_names.size() + info_.blendshape_names.size();
    if (value_count_ > kMaxV2Values)
        throw std::invalid_argument("packet schema: " + std::to_string(value_count_) + " values exceed the " +
                                    std::to_string(kMaxV2Values) + " of a " + std::to_string(kMaxPacketSize) +
                                    "-byte packet");
    text_ = schema_text(info_, packet_size());
    if (text_.size() > kMaxSchemaText)
        throw std::invalid_argument("packet schema: text of " + std::to_string(text_.size()) + " bytes");
    id_ = crc32_ieee(text_.data(), text_.size());
    datagram_.assign(kSchemaHeaderSize + text_.size() + 4, 0);
    std::uint8_t* p = datagram_.data();
    store_be<std::uint32_t>(p, kSchemaMagic);
    store_be<std::uint16_t>(p + 4, kSchemaVersion);
    store_be<std::uint32_t>(p + 8, id_);
    store_be<std::uint32_t>(p + 12, static_cast<std::uint32_t>(text_.size()));
    std::copy(text_.begin(), text_.end(), p + kSchemaHeaderSize);
    const std::size_t body = kSchemaHeaderSize + text_.size();
    store_be<std::uint32_t>(p + body, crc32_ieee(p, body));
}

std::uint16_t PacketSchema::schema_register(std::size_t index) const {
    const std::size_t text_at = schema_reg::kText - schema_reg::kBase;
    switch (index) {
        case 0:
            return static_cast<std::uint16_t>(id_ >> 16);
        case 1:
            return static_cast<std::uint16_t>(id_ & 0xFFFF);
        case 2:
            return kPacketVersion2;
        case 3:
            return static_cast<std::uint16_t>(packet_size());
        case 4:
            return static_cast<std::uint16_t>(text_.size());
        default:
            break;
    }
    if (index < text_at) return 0;
    const std::size_t byte = 2 * (index - text_at);
    auto at = [&](std::size_t i) { return i < text_.size() ? static_cast<std::uint8_t>(text_[i]) : 0; };
    return static_cast<std::uint16_t>((at(byte) << 8) | at(byte + 1));
}

std::size_t encode_v2_into(const ParamPacket& packet, const PacketSchema& schema,
                           std::span<std::uint8_t, kMaxPacketSize> out) {
    namespace o = offset2;
    std::uint8_t* p = out.data();
    const std::size_t size = schema.packet_size();
    std::fill(p, p + size, std::uint8_t{0});
    store_be<std::uint32_t>(p + o::magic, kPacketMagic);
    store_be<std::uint16_t>(p + o::version, kPacketVersion2);
    store_be<std::uint16_t>(p + o::length, static_cast<std::uint16_t>(size));
    store_be<std::uint32_t>(p + o::schema_id, schema.id());
    store_be<std::uint16_t>(p + o::unit_id, packet.unit_id);
    p[o::state] = static_cast<std::uint8_t>(packet.state);
    p[o::view_id] = packet.view_id;
    store_be<std::uint32_t>(p + o::session_id, packet.session_id);
    store_be<std::uint64_t>(p + o::frame_seq, packet.frame_seq);
    store_be<std::uint64_t>(p + o::mono_ns, static_cast<std::uint64_t>(packet.mono_ns));
    store_be<std::uint64_t>(p + o::real_ns, static_cast<std::uint64_t>(packet.real_ns));
    p[o::tc_hours] = packet.tc_hours;
    p[o::tc_minutes] = packet.tc_minutes;
    p[o::tc_seconds] = packet.tc_seconds;
    p[o::tc_frames] = packet.tc_frames;
    store_be<std::uint32_t>(p + o::tc_label, packet.tc_label);
    p[o::tc_flag] = packet.tc_flag;
    p[o::tc_drop_frame] = packet.tc_drop_frame ? 1 : 0;
    store_be<std::uint16_t>(p + o::iterations, packet.iterations);
    store_be<std::uint16_t>(p + o::value_count, static_cast<std::uint16_t>(schema.value_count()));
    const float pose[kFirstAuValue] = {packet.rx, packet.ry, packet.rz,      packet.scale,
                                       packet.tx, packet.ty, packet.residual};
    std::uint8_t* v = p + o::values;
    for (std::size_t i = 0; i < kFirstAuValue; ++i) store_f32_be(v + 4 * i, pose[i]);
    const std::size_t aus = schema.info().au_names.size(), blends = schema.info().blendshape_names.size();
    for (std::size_t i = 0; i < aus && i < packet.au_count; ++i)
        store_f32_be(v + 4 * (kFirstAuValue + i), packet.au[i]);
    for (std::size_t i = 0; i < blends && i < packet.blend_count; ++i)
        store_f32_be(v + 4 * (kFirstAuValue + aus + i), packet.blend[i]);
    store_be<std::uint32_t>(p + size - 4, crc32_ieee(p, size - 4));
    return size;
}

std::optional<PacketPreamble> read_v2_preamble(std::span<const std::uint8_t> bytes) {
    if (bytes.size() < kV2HeaderSize + 4 || bytes.size() > kMaxPacketSize) return std::nullopt;
    const std::uint8_t* p = bytes.data();
    PacketPreamble pre{load_be<std::uint16_t>(p + offset2::version),
                       load_be<std::uint16_t>(p + offset2::length),
                       load_be<std::uint32_t>(p + offset2::schema_id)};
    if (load_be<std::uint32_t>(p) != kPacketMagic || pre.version != kPacketVersion2 ||
        pre.length != bytes.size())
        return std::nullopt;
    return pre;
}

bool is_packet_image(std::span<const std::uint8_t> bytes) {
    return bytes.size() == kPacketSize || read_v2_preamble(bytes).has_value();
}

namespace {
bool fail(std::string* error, const std::string& text) {
    if (error) *error = text;
    return false;
}
bool check_v2(std::span<const std::uint8_t> bytes, const PacketSchema& schema, std::string* error) {
    const auto pre = read_v2_preamble(bytes);
    if (!pre) return fail(error, "not a version-2 packet of " + std::to_string(bytes.size()) + " bytes");
    if (pre->schema_id != schema.id() || bytes.size() != schema.packet_size())
        return fail(error, "packet of schema " + std::to_string(pre->schema_id) + " read with schema " +
                               std::to_string(schema.id()));
    const std::uint8_t* p = bytes.data();
    const std::size_t n = bytes.size();
    if (load_be<std::uint32_t>(p + n - 4) != crc32_ieee(p, n - 4)) return fail(error, "CRC mismatch");
    if (p[offset2::state] > static_cast<std::uint8_t>(kLastPacketState))
        return fail(error, "unknown frame state " + std::to_string(p[offset2::state]));
    return true;
}
}  // namespace

std::optional<ParamPacket> decode_v2(std::span<const std::uint8_t> bytes, const PacketSchema& schema,
                                     std::string* error) {
    namespace o = offset2;
    if (!check_v2(bytes, schema, error)) return std::nullopt;
    const std::uint8_t* p = bytes.data();
    ParamPacket k;
    k.version = kPacketVersion2;
    k.unit_id = load_be<std::uint16_t>(p + o::unit_id);
    k.state = static_cast<FrameState>(p[o::state]);
    k.view_id = p[o::view_id];
    k.session_id = load_be<std::uint32_t>(p + o::session_id);
    k.frame_seq = load_be<std::uint64_t>(p + o::frame_seq);
    k.mono_ns = static_cast<std::int64_t>(load_be<std::uint64_t>(p + o::mono_ns));
    k.real_ns = static_cast<std::int64_t>(load_be<std::uint64_t>(p + o::real_ns));
    k.tc_hours = p[o::tc_hours];
    k.tc_minutes = p[o::tc_minutes];
    k.tc_seconds = p[o::tc_seconds];
    k.tc_frames = p[o::tc_frames];
    k.tc_label = load_be<std::uint32_t>(p + o::tc_label);
    k.tc_flag = p[o::tc_flag];
    k.tc_drop_frame = p[o::tc_drop_frame] != 0;
    k.iterations = load_be<std::uint16_t>(p + o::iterations);
    const std::uint8_t* v = p + o::values;
    float* pose[kFirstAuValue] = {&k.rx, &k.ry, &k.rz, &k.scale, &k.tx, &k.ty, &k.residual};
    for (std::size_t i = 0; i < kFirstAuValue; ++i) *pose[i] = load_f32_be(v + 4 * i);
    const std::size_t aus = schema.info().au_names.size(), blends = schema.info().blendshape_names.size();
    k.au_count = static_cast<std::uint8_t>(aus);
    for (std::size_t i = 0; i < aus; ++i) k.au[i] = load_f32_be(v + 4 * (kFirstAuValue + i));
    k.blend_count = static_cast<std::uint8_t>(blends);
    for (std::size_t i = 0; i < blends; ++i) k.blend[i] = load_f32_be(v + 4 * (kFirstAuValue + aus + i));
    return k;
}

void SchemaRegistry::publish(std::shared_ptr<const PacketSchema> schema) {
    if (!schema) return;
    std::lock_guard lock(mu_);
    if (recent_[0] && recent_[0]->id() == schema->id()) return;
    for (std::size_t i = recent_.size() - 1; i > 0; --i) recent_[i] = recent_[i - 1];
    recent_[0] = std::move(schema);
}

std::shared_ptr<const PacketSchema> SchemaRegistry::find(std::uint32_t id) const {
    std::lock_guard lock(mu_);
    for (const auto& s : recent_)
        if (s && s->id() == id) return s;
    return nullptr;
}

std::shared_ptr<const PacketSchema> SchemaRegistry::current() const {
    std::lock_guard lock(mu_);
    return recent_[0];
}

}  // namespace facecap::downstream
