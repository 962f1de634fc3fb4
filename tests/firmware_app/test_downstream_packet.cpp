// Tests of the parameter packet: CRC-32 against zlib's check values, byte layout, round trip, rejection.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "downstream_test_util.hpp"
#include "facecap/downstream/modbus_client.hpp"
#include "facecap/downstream/packet.hpp"

namespace ds = facecap::downstream;
using facecap::test::make_packet;

namespace {

std::vector<std::uint8_t> bytes_of(const std::string& s) {
    return {s.begin(), s.end()};
}

std::uint64_t be(const std::vector<std::uint8_t>& b, std::size_t at, std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v = (v << 8) | b[at + i];
    return v;
}
float be_float(const std::vector<std::uint8_t>& b, std::size_t at) {
    return std::bit_cast<float>(static_cast<std::uint32_t>(be(b, at, 4)));
}

}  // namespace

TEST(DownstreamCrc, MatchesZlibCheckValues) {
    // Values of zlib's crc32() (python3 -c "import zlib; print(hex(zlib.crc32(b'...')))").
    EXPECT_EQ(ds::crc32_ieee(bytes_of("123456789")), 0xCBF43926u);
    EXPECT_EQ(ds::crc32_ieee(bytes_of("")), 0x00000000u);
    EXPECT_EQ(ds::crc32_ieee(bytes_of("a")), 0xE8B7BE43u);
    EXPECT_EQ(ds::crc32_ieee(bytes_of("abc")), 0x352441C2u);
    EXPECT_EQ(ds::crc32_ieee(bytes_of("The quick brown fox jumps over the lazy dog")), 0x414FA339u);
    EXPECT_EQ(ds::crc32_ieee(std::vector<std::uint8_t>(32, 0x00)), 0x190A55ADu);
    EXPECT_EQ(ds::crc32_ieee(std::vector<std::uint8_t>(32, 0xFF)), 0xFF6CAB0Bu);
}

TEST(DownstreamCrc, ContinuesLikeZlib) {
    std::mt19937 rng(7);
    std::vector<std::uint8_t> data(1000);
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    const std::uint32_t whole = ds::crc32_ieee(data);
    for (std::size_t split : {0u, 1u, 137u, 999u, 1000u}) {
        const std::uint32_t first = ds::crc32_ieee(std::span(data).first(split));
        EXPECT_EQ(ds::crc32_ieee(std::span(data).subspan(split), first), whole) << "split at " << split;
    }
}

TEST(DownstreamPacket, LayoutIsBigEndianAsDocumented) {
    const ds::ParamPacket p = make_packet(0x0102030405060708ULL, 0xA1B2C3D4u, 0xBEEF);
    const auto b = ds::encode(p);
    ASSERT_EQ(b.size(), ds::kPacketSize);
    EXPECT_EQ(be(b, 0, 4), 0x46434150u);  // "FCAP"
    EXPECT_EQ(std::string(b.begin(), b.begin() + 4), "FCAP");
    EXPECT_EQ(be(b, 4, 2), 1u);
    EXPECT_EQ(be(b, 6, 2), 0xBEEFu);
    EXPECT_EQ(be(b, 8, 4), 0xA1B2C3D4u);
    EXPECT_EQ(be(b, 12, 8), 0x0102030405060708ULL);
    EXPECT_EQ(static_cast<std::int64_t>(be(b, 20, 8)), p.mono_ns);
    EXPECT_EQ(static_cast<std::int64_t>(be(b, 28, 8)), p.real_ns);
    EXPECT_EQ(b[36], static_cast<std::uint8_t>(p.state));
    EXPECT_EQ(b[37], p.view_id);
    const float pose[6] = {p.rx, p.ry, p.rz, p.scale, p.tx, p.ty};
    for (int i = 0; i < 6; ++i) EXPECT_EQ(be_float(b, 38 + 4 * i), pose[i]) << "pose " << i;
    EXPECT_EQ(b[62], p.au_count);
    EXPECT_EQ(b[63], 0);
    for (std::size_t i = 0; i < ds::kMaxAus; ++i)
        EXPECT_EQ(be_float(b, 64 + 4 * i), i < p.au_count ? p.au[i] : 0.0f) << "au " << i;
    EXPECT_EQ(be_float(b, 128), p.residual);
    EXPECT_EQ(be(b, 132, 2), p.iterations);
    EXPECT_EQ(be(b, 134, 2), 0u);
    EXPECT_EQ(be(b, 136, 4), ds::crc32_ieee(std::span(b).first(136)));
}

TEST(DownstreamPacket, NegativeTimestampsAndUnusedAuSlots) {
    ds::ParamPacket p = make_packet(5);
    p.mono_ns = -1;
    p.real_ns = std::numeric_limits<std::int64_t>::min();
    p.au_count = 2;
    p.au.fill(9.0f);  // slots 2.. are not sent
    const auto b = ds::encode(p);
    EXPECT_EQ(be(b, 20, 8), 0xFFFFFFFFFFFFFFFFULL);
    EXPECT_EQ(be(b, 28, 8), 0x8000000000000000ULL);
    EXPECT_EQ(be(b, 72, 4), 0u);
    const auto back = ds::decode(b);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->mono_ns, -1);
    EXPECT_EQ(back->real_ns, std::numeric_limits<std::int64_t>::min());
    EXPECT_EQ(back->au[1], 9.0f);
    EXPECT_EQ(back->au[2], 0.0f);
}

TEST(DownstreamPacket, RoundTripIsExact) {
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<float> any(-1e6f, 1e6f);
    for (int n = 0; n < 500; ++n) {
        ds::ParamPacket p;
        p.unit_id = static_cast<std::uint16_t>(rng());
        p.session_id = static_cast<std::uint32_t>(rng());
        p.frame_seq = rng();
        p.mono_ns = static_cast<std::int64_t>(rng());
        p.real_ns = static_cast<std::int64_t>(rng());
        p.state = static_cast<ds::FrameState>(rng() % 4);
        p.view_id = static_cast<std::uint8_t>(rng());
        p.rx = any(rng), p.ry = any(rng), p.rz = any(rng), p.scale = any(rng), p.tx = any(rng),
        p.ty = any(rng);
        p.au_count = static_cast<std::uint8_t>(rng() % (ds::kMaxAus + 1));
        for (std::size_t i = 0; i < p.au_count; ++i) p.au[i] = any(rng);
        p.residual = any(rng);
        p.iterations = static_cast<std::uint16_t>(rng());
        std::string error;
        const auto back = ds::decode(ds::encode(p), &error);
        ASSERT_TRUE(back) << error;
        EXPECT_EQ(*back, p);
    }
    // Special float values travel bit for bit.
    ds::ParamPacket p = make_packet(1);
    p.rx = -0.0f;
    p.ry = std::numeric_limits<float>::infinity();
    p.rz = std::numeric_limits<float>::denorm_min();
    p.residual = std::numeric_limits<float>::quiet_NaN();
    const auto back = ds::decode(ds::encode(p));
    ASSERT_TRUE(back);
    EXPECT_TRUE(std::signbit(back->rx));
    EXPECT_EQ(back->ry, p.ry);
    EXPECT_EQ(back->rz, p.rz);
    EXPECT_EQ(std::bit_cast<std::uint32_t>(back->residual), std::bit_cast<std::uint32_t>(p.residual));
}

TEST(DownstreamPacket, EncodeIntoMatchesEncode) {
    const auto p = make_packet(77);
    std::array<std::uint8_t, ds::kPacketSize> out;
    out.fill(0xAA);
    ds::encode_into(p, out);
    EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.end()), ds::encode(p));
}

TEST(DownstreamPacket, AuCountAboveMaximumIsSentAsMaximum) {
    ds::ParamPacket p = make_packet(3);
    p.au_count = 200;
    const auto back = ds::decode(ds::encode(p));
    ASSERT_TRUE(back);
    EXPECT_EQ(back->au_count, ds::kMaxAus);
}

TEST(DownstreamPacket, DecodeRejectsWithAReason) {
    const auto good = ds::encode(make_packet(9));
    std::string error;

    EXPECT_FALSE(ds::decode(std::span(good).first(139), &error));
    EXPECT_NE(error.find("139 bytes"), std::string::npos) << error;
    auto longer = good;
    longer.push_back(0);
    EXPECT_FALSE(ds::decode(longer, &error));
    EXPECT_NE(error.find("141 bytes"), std::string::npos) << error;

    auto reseal = [](std::vector<std::uint8_t> b) {  // a valid CRC over modified content
        const auto crc = ds::crc32_ieee(std::span(b).first(136));
        for (int i = 0; i < 4; ++i) b[136 + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
        return b;
    };
    auto bad_magic = good;
    bad_magic[0] = 'X';
    EXPECT_FALSE(ds::decode(reseal(bad_magic), &error));
    EXPECT_NE(error.find("magic"), std::string::npos) << error;

    auto bad_version = good;
    bad_version[5] = 2;
    EXPECT_FALSE(ds::decode(reseal(bad_version), &error));
    EXPECT_NE(error.find("version 2"), std::string::npos) << error;

    auto bad_crc = good;
    bad_crc[139] ^= 1;
    EXPECT_FALSE(ds::decode(bad_crc, &error));
    EXPECT_NE(error.find("CRC"), std::string::npos) << error;

    auto bad_au = good;
    bad_au[62] = 17;
    EXPECT_FALSE(ds::decode(reseal(bad_au), &error));
    EXPECT_NE(error.find("au_count 17"), std::string::npos) << error;

    auto bad_state = good;
    bad_state[36] = 4;
    EXPECT_FALSE(ds::decode(reseal(bad_state), &error));
    EXPECT_NE(error.find("state 4"), std::string::npos) << error;

    EXPECT_FALSE(ds::decode(std::span(good).first(139)));  // no error string wanted
}

TEST(DownstreamPacket, EverySingleBitFlipIsDetected) {
    const auto good = ds::encode(make_packet(1234));
    for (std::size_t bit = 0; bit < 8 * good.size(); ++bit) {
        auto b = good;
        b[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
        EXPECT_FALSE(ds::decode(b)) << "flip of bit " << bit << " went unnoticed";
    }
}

TEST(DownstreamPacket, RegistersAreBigEndianWords) {
    const auto b = ds::encode(make_packet(42));
    const auto regs = ds::to_registers(b);
    ASSERT_EQ(regs.size(), ds::kPacketRegisters);
    EXPECT_EQ(regs[0], 0x4643);  // "FC"
    EXPECT_EQ(regs[1], 0x4150);  // "AP"
    EXPECT_EQ(regs[2], 1);
    EXPECT_EQ(ds::from_registers(regs), b);
}

TEST(DownstreamPacket, DocsExampleIsWhatTheEncoderProduces) {
    const std::string path = std::string(FACECAP_SOURCE_DIR) + "/docs/protocol.md";
    const auto docs_bytes = facecap::test::docs_example_bytes(facecap::test::read_text_file(path));
    ASSERT_EQ(docs_bytes.size(), ds::kPacketSize)
        << path << ": example packet hex dump missing or incomplete";
    EXPECT_EQ(facecap::test::to_hex(docs_bytes),
              facecap::test::to_hex(ds::encode(facecap::test::docs_example_packet())));
    std::string error;
    const auto decoded = ds::decode(docs_bytes, &error);
    ASSERT_TRUE(decoded) << error;
    EXPECT_EQ(*decoded, facecap::test::docs_example_packet());
}

TEST(DownstreamRtu, TransactionTimeFollowsTheLineSettings) {
    using std::chrono::microseconds;
    // 157 characters of 10 bits at 115200 baud plus two 1.75 ms silences (docs/protocol.md table).
    EXPECT_EQ(ds::rtu_transaction_time(115200), microseconds(17128));
    EXPECT_EQ(ds::rtu_transaction_time(9600), microseconds(170833));  // 3.5-character silences below 19200
    EXPECT_EQ(ds::rtu_transaction_time(19200, 'E'),
              microseconds(static_cast<long long>(157 * 11e6 / 19200 + 2 * 3.5 * 11e6 / 19200 + 0.5)));
    EXPECT_NEAR(ds::rtu_recommended_rate_hz(115200), 29.19, 0.01);
    EXPECT_GT(ds::rtu_recommended_rate_hz(230400), ds::rtu_recommended_rate_hz(115200));
    EXPECT_THROW(ds::rtu_transaction_time(0), std::invalid_argument);
}
