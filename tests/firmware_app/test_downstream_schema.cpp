// Packet version 2 and its schema: the unit's encoder read back by a receiver that knows only the preamble,
// the CRC rule and the schema text (schema_decoder.hpp); the schema datagram, the Modbus schema block (a
// libmodbus client against the server), the UDP sender's announcements, the senders' variable-size images.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <random>
#include <thread>

#include "downstream_test_util.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/schema.hpp"
#include "facecap/downstream/udp_sender.hpp"
#include "schema_decoder.hpp"

namespace ds = facecap::downstream;
namespace test = facecap::test;
using namespace std::chrono_literals;

namespace {

ds::SchemaInfo info(std::size_t aus, std::size_t blends) {
    ds::SchemaInfo i;
    i.unit_id = 3;
    i.model_name = "ana";
    i.model_crc32 = "89abcdef";
    for (std::size_t k = 0; k < aus; ++k) i.au_names.push_back("AUV" + std::to_string(k));
    for (std::size_t k = 0; k < blends; ++k) i.blendshape_names.push_back("shape" + std::to_string(k));
    i.au_limit = 1.5;
    i.frame_rate = 25;
    i.timecode_rate = "25";
    i.image_width = 720;
    i.image_height = 576;
    return i;
}

ds::ParamPacket random_packet(std::mt19937_64& rng, const ds::PacketSchema& s) {
    std::uniform_real_distribution<float> any(-1e4f, 1e4f);
    ds::ParamPacket p;
    p.unit_id = static_cast<std::uint16_t>(rng());
    p.session_id = static_cast<std::uint32_t>(rng());
    p.frame_seq = rng() >> 1;
    p.mono_ns = static_cast<std::int64_t>(rng());
    p.real_ns = static_cast<std::int64_t>(rng());
    p.state = static_cast<ds::FrameState>(rng() % 4);
    p.view_id = static_cast<std::uint8_t>(rng());
    p.rx = any(rng), p.ry = any(rng), p.rz = any(rng), p.scale = any(rng), p.tx = any(rng), p.ty = any(rng);
    p.residual = any(rng);
    p.iterations = static_cast<std::uint16_t>(rng());
    p.au_count = static_cast<std::uint8_t>(s.info().au_names.size());
    for (std::size_t i = 0; i < p.au_count; ++i) p.au[i] = any(rng);
    p.blend_count = static_cast<std::uint8_t>(s.info().blendshape_names.size());
    for (std::size_t i = 0; i < p.blend_count; ++i) p.blend[i] = any(rng);
    p.tc_hours = static_cast<std::uint8_t>(rng() % 24), p.tc_minutes = static_cast<std::uint8_t>(rng() % 60);
    p.tc_seconds = static_cast<std::uint8_t>(rng() % 60), p.tc_frames = static_cast<std::uint8_t>(rng() % 30);
    p.tc_label = static_cast<std::uint32_t>(rng());
    p.tc_flag = static_cast<std::uint8_t>(rng() % 3);
    p.tc_drop_frame = rng() % 2;
    p.version = ds::kPacketVersion2;
    return p;
}

std::vector<std::uint8_t> encode(const ds::ParamPacket& p, const ds::PacketSchema& s) {
    std::array<std::uint8_t, ds::kMaxPacketSize> image{};
    const std::size_t n = ds::encode_v2_into(p, s, image);
    return {image.begin(), image.begin() + static_cast<std::ptrdiff_t>(n)};
}

}  // namespace

TEST(DownstreamSchema, AReceiverDecodesEveryFieldThroughTheSchemaText) {
    std::mt19937_64 rng(20);
    for (auto [aus, blends] : {std::pair<std::size_t, std::size_t>{0, 0}, {6, 0}, {6, 20}, {16, 52}}) {
        const ds::PacketSchema schema(info(aus, blends));
        test::SchemaBook book;
        ASSERT_TRUE(book.add(schema.datagram()));
        ASSERT_EQ(book.schemas().size(), 1u);
        EXPECT_EQ(book.schemas().begin()->first, schema.id());
        for (int n = 0; n < 200; ++n) {
            const ds::ParamPacket p = random_packet(rng, schema);
            const auto bytes = encode(p, schema);
            ASSERT_EQ(bytes.size(), schema.packet_size());
            ASSERT_EQ(bytes.size(), 64 + 4 * (7 + aus + blends));
            std::string error;
            const auto back = book.decode(bytes, &error);
            ASSERT_TRUE(back) << error;
            EXPECT_EQ(*back, p);
            const auto mine = ds::decode_v2(bytes, schema, &error);  // the unit's own decoder agrees
            ASSERT_TRUE(mine) << error;
            EXPECT_EQ(*mine, p);
        }
    }
}

TEST(DownstreamSchema, TheTextStatesNamesUnitsRangesAndTheTake) {
    const ds::PacketSchema schema(info(2, 1));
    const auto j = nlohmann::json::parse(schema.text());
    EXPECT_EQ(schema.id(), ds::crc32_ieee(schema.text().data(), schema.text().size()));
    EXPECT_EQ(j.at("packet_version"), 2);
    EXPECT_EQ(j.at("packet_bytes"), schema.packet_size());
    EXPECT_EQ(j.at("model").at("name"), "ana");
    EXPECT_EQ(j.at("model").at("au_set"), "CANDIDE-3");
    EXPECT_EQ(j.at("projection"), "weak_perspective");
    EXPECT_EQ(j.at("frame_rate"), 25);
    EXPECT_EQ(j.at("timecode").at("rate"), "25");
    std::map<std::string, nlohmann::json> by_name;
    for (const auto& f : j.at("fields")) by_name[f.at("name")] = f;
    EXPECT_EQ(by_name.at("rx").at("unit"), "deg");
    EXPECT_EQ(by_name.at("tx").at("max"), 720);
    EXPECT_EQ(by_name.at("AUV1").at("min"), -1.5);
    EXPECT_EQ(by_name.at("AUV1").at("group"), "au");
    EXPECT_EQ(by_name.at("shape0").at("max"), 1);
    EXPECT_EQ(by_name.at("shape0").at("offset"), 60 + 4 * 9);
    EXPECT_EQ(by_name.at("crc32").at("offset"), schema.packet_size() - 4);
    // Another take's AUs, model or rate is another schema.
    ds::SchemaInfo other = info(2, 1);
    other.au_names[1] = "AUV9";
    EXPECT_NE(ds::PacketSchema(other).id(), schema.id());
    other = info(2, 1);
    other.timecode_rate = "30";
    EXPECT_NE(ds::PacketSchema(other).id(), schema.id());
}

TEST(DownstreamSchema, RefusesWhatDoesNotFitAndBadPackets) {
    EXPECT_THROW(ds::PacketSchema(info(17, 0)), std::invalid_argument);
    EXPECT_THROW(ds::PacketSchema(info(16, 53)), std::invalid_argument);
    EXPECT_EQ(ds::PacketSchema(info(16, 52)).packet_size(), ds::kMaxPacketSize);  // 75 values: 364 bytes
    ds::SchemaInfo bad = info(1, 0);
    bad.au_names[0] = "";
    EXPECT_THROW(ds::PacketSchema{bad}, std::invalid_argument);

    const ds::PacketSchema schema(info(6, 0)), other(info(5, 0));
    std::mt19937_64 rng(3);
    auto bytes = encode(random_packet(rng, schema), schema);
    std::string error;
    EXPECT_FALSE(ds::decode_v2(bytes, other, &error));
    EXPECT_NE(error.find("schema"), std::string::npos) << error;
    bytes[70] ^= 1;
    EXPECT_FALSE(ds::decode_v2(bytes, schema, &error));
    EXPECT_EQ(error, "CRC mismatch");
    test::SchemaBook book;  // no schema yet: the receiver cannot decode, and says why
    EXPECT_FALSE(book.decode(encode(random_packet(rng, schema), schema), &error));
    EXPECT_EQ(error, "unknown schema");
    // A version-1 image is not a version-2 preamble; both are images a sender takes.
    const auto v1 = ds::encode(test::make_packet(1));
    EXPECT_FALSE(ds::read_v2_preamble(v1));
    EXPECT_TRUE(ds::is_packet_image(v1));
    EXPECT_TRUE(ds::is_packet_image(encode(random_packet(rng, schema), schema)));
    EXPECT_FALSE(ds::is_packet_image(std::vector<std::uint8_t>(116, 0)));
}

// ---- the Modbus schema block ----

namespace {
class NoControl final : public ds::ControlHandler {
  public:
    bool on_start() override { return false; }
    bool on_stop() override { return false; }
    bool on_metadata(const std::string&, const std::string&, const std::string&) override { return false; }
    bool on_select_model(int) override { return false; }
};

// Input registers [address, address + count) read by libmodbus in reads of at most 125; empty on an error.
std::vector<std::uint16_t> read_input(int port, int address, int count, int* error = nullptr) {
    modbus_t* ctx = modbus_new_tcp("127.0.0.1", port);
    std::vector<std::uint16_t> r(static_cast<std::size_t>(count));
    bool ok = modbus_connect(ctx) == 0;
    for (int at = 0; ok && at < count; at += 125) {
        const int n = std::min(125, count - at);
        ok = modbus_read_input_registers(ctx, address + at, n, r.data() + at) == n;
        if (!ok && error) *error = errno;
    }
    modbus_close(ctx);
    modbus_free(ctx);
    if (!ok) r.clear();
    return r;
}

ds::ControlServerConfig server_config(std::shared_ptr<const ds::SchemaRegistry> schemas) {
    ds::ControlServerConfig c;
    c.port = 0;
    c.allow_list = {"127.0.0.0/8"};
    c.schemas = std::move(schemas);
    return c;
}
}  // namespace

TEST(DownstreamSchema, ModbusSchemaBlockServesTheCurrentSchema) {
    auto registry = std::make_shared<ds::SchemaRegistry>();
    NoControl handler;
    ds::ControlServer server(server_config(registry), handler);
    EXPECT_EQ(read_input(server.port(), 0, 1), std::vector<std::uint16_t>{2});        // MAP_VERSION 2
    EXPECT_EQ(read_input(server.port(), 1000, 8), std::vector<std::uint16_t>(8, 0));  // no take yet

    auto schema = std::make_shared<const ds::PacketSchema>(info(6, 4));
    registry->publish(schema);
    const auto head = read_input(server.port(), ds::schema_reg::kBase, 8);
    ASSERT_EQ(head.size(), 8u);
    EXPECT_EQ((std::uint32_t{head[0]} << 16) | head[1], schema->id());
    EXPECT_EQ(head[2], 2);
    EXPECT_EQ(head[3], schema->packet_size());
    EXPECT_EQ(head[4], schema->text().size());
    const int text_registers = static_cast<int>((schema->text().size() + 1) / 2);
    const auto text = read_input(server.port(), ds::schema_reg::kText, text_registers);
    ASSERT_EQ(text.size(), static_cast<std::size_t>(text_registers));
    std::string got;
    for (auto r : text) got += {static_cast<char>(r >> 8), static_cast<char>(r & 0xFF)};
    got.resize(schema->text().size());
    EXPECT_EQ(got, schema->text());
    // The last register of the block reads 0; one past it is exception 02.
    EXPECT_EQ(read_input(server.port(), ds::schema_reg::kEnd - 1, 1), std::vector<std::uint16_t>{0});
    int error = 0;
    EXPECT_TRUE(read_input(server.port(), ds::schema_reg::kEnd - 1, 2, &error).empty());
    EXPECT_EQ(error, EMBXILADD);
    server.stop();

    // Version 1 selected (no registry): MAP_VERSION 1 and no block.
    ds::ControlServer v1(server_config(nullptr), handler);
    EXPECT_EQ(read_input(v1.port(), 0, 1), std::vector<std::uint16_t>{1});
    error = 0;
    EXPECT_TRUE(read_input(v1.port(), 1000, 1, &error).empty());
    EXPECT_EQ(error, EMBXILADD);
}

// ---- UDP: schema datagrams beside the packets ----

namespace {
struct Listener {
    int fd = -1, port = 0;
    Listener() {
        fd = ::socket(AF_INET, SOCK_DGRAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
        socklen_t len = sizeof a;
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
        port = ntohs(a.sin_port);
    }
    ~Listener() { ::close(fd); }
    // Next datagram and its sender's port; empty after 2 s.
    std::vector<std::uint8_t> receive(int* from_port = nullptr) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 2000) <= 0) return {};
        std::vector<std::uint8_t> b(65536);
        sockaddr_in from{};
        socklen_t len = sizeof from;
        const ssize_t n = ::recvfrom(fd, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
        b.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
        if (from_port) *from_port = ntohs(from.sin_port);
        return b;
    }
    void send_to(int to_port, const std::string& text) {
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        a.sin_port = htons(static_cast<std::uint16_t>(to_port));
        ::sendto(fd, text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    }
};
bool is_schema(const std::vector<std::uint8_t>& d) {
    return d.size() > 4 && d[0] == 'F' && d[3] == 'C';
}
}  // namespace

TEST(DownstreamSchema, UdpAnnouncesEachSchemaFirstAndOnRequest) {
    Listener receiver;
    auto registry = std::make_shared<ds::SchemaRegistry>();
    auto first = std::make_shared<const ds::PacketSchema>(info(6, 0));
    auto second = std::make_shared<const ds::PacketSchema>(info(5, 3));
    registry->publish(first);
    registry->publish(second);
    ds::UdpSender udp(ds::UdpConfig{"127.0.0.1", receiver.port}, registry, std::chrono::hours(1));
    ASSERT_TRUE(udp.connect());
    std::mt19937_64 rng(5);
    auto send = [&](const ds::PacketSchema& s) { EXPECT_TRUE(udp.send(encode(random_packet(rng, s), s))); };

    send(*first);
    send(*first);
    EXPECT_EQ(receiver.receive(), first->datagram());  // the schema, then the packets
    EXPECT_EQ(receiver.receive().size(), first->packet_size());
    EXPECT_EQ(receiver.receive().size(), first->packet_size());
    send(*second);  // a new schema: announced before its first packet
    int unit_port = 0;
    EXPECT_EQ(receiver.receive(&unit_port), second->datagram());
    EXPECT_EQ(receiver.receive().size(), second->packet_size());
    receiver.send_to(unit_port, "FCSQ please");  // a receiver that missed it asks
    std::this_thread::sleep_for(50ms);
    send(*second);
    EXPECT_EQ(receiver.receive(), second->datagram());
    EXPECT_EQ(receiver.receive().size(), second->packet_size());
    send(*second);  // asked once, sent once; the interval (an hour here) is not over
    const auto next = receiver.receive();
    EXPECT_FALSE(is_schema(next));
    EXPECT_EQ(udp.schemas_sent(), 3u);
    // A version-1 image never brings a schema.
    EXPECT_TRUE(udp.send(ds::encode(test::make_packet(1))));
    EXPECT_EQ(receiver.receive().size(), ds::kPacketSize);
}

TEST(DownstreamSchema, UdpRepeatsTheSchemaEveryInterval) {
    Listener receiver;
    auto registry = std::make_shared<ds::SchemaRegistry>();
    auto schema = std::make_shared<const ds::PacketSchema>(info(6, 0));
    registry->publish(schema);
    ds::UdpSender udp(ds::UdpConfig{"127.0.0.1", receiver.port}, registry, 100ms);
    ASSERT_TRUE(udp.connect());
    std::mt19937_64 rng(6);
    int schemas = 0, packets = 0;
    const auto until = std::chrono::steady_clock::now() + 450ms;
    while (std::chrono::steady_clock::now() < until) {
        EXPECT_TRUE(udp.send(encode(random_packet(rng, *schema), *schema)));
        std::this_thread::sleep_for(10ms);
    }
    for (auto d = receiver.receive(); !d.empty(); d = receiver.receive()) {
        (is_schema(d) ? schemas : packets)++;
        if (packets + schemas > 1000) break;
        pollfd p{receiver.fd, POLLIN, 0};
        if (::poll(&p, 1, 0) <= 0) break;
    }
    EXPECT_GE(schemas, 4);  // at 0, 100, 200, 300, 400 ms (the VM may stretch a sleep)
    EXPECT_LE(schemas, 6);
    EXPECT_EQ(udp.schemas_sent(), static_cast<std::uint64_t>(schemas));
}
