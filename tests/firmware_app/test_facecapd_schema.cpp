// What receivers get (issue 20): facecapd on host-sim (virtual time, smoothing off) sends packet version 2,
// and the receivers decode it through the take's schema only: the decoder printed in docs/protocol.md over
// UDP (schema datagrams), the same decoder over a pymodbus server's log with the take's packet_schema.json,
// and the tests' C++ receiver. Every field a packet and frames.csv both carry must agree at float32
// precision. With downstream.packet_version 1 the documented version-1 decoder reads the take unchanged.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <map>
#include <sstream>

#include "facecap/session/rows_file.hpp"
#include "facecapd_harness.hpp"

namespace {

namespace fs = std::filesystem;
namespace test = facecap::test;
namespace session = facecap::session;
using namespace std::chrono_literals;
using nlohmann::json;

const std::string kPython = "/usr/bin/python3";
const std::string kDocDecoder = std::string(FACECAP_SOURCE_DIR) + "/tests/firmware_app/doc_decoder.py";
const std::string kPymodbusPeer = std::string(FACECAP_SOURCE_DIR) + "/tests/firmware_app/pymodbus_peer.py";
constexpr int kFrames = 40;  // Talking Face 0..195, every 5th

std::unique_ptr<test::ChildProcess> start(const std::vector<std::string>& argv, const std::string& err,
                                          int& port) {
    auto p = std::make_unique<test::ChildProcess>(argv, err);
    const auto line = p->read_line(20s);
    EXPECT_TRUE(line && line->rfind("READY ", 0) == 0) << argv[1] << ": " << test::slurp(err);
    port = line && line->rfind("READY ", 0) == 0 ? std::stoi(line->substr(6)) : 0;
    return p;
}

// The lines of a decoder's output that start with `tag`, without it.
std::vector<std::string> tagged(const std::string& output, const std::string& tag) {
    std::vector<std::string> out;
    std::istringstream lines(output);
    for (std::string line; std::getline(lines, line);) {
        EXPECT_NE(line.rfind("ERROR", 0), 0u) << line;
        if (line.rfind(tag, 0) == 0) out.push_back(line.substr(tag.size()));
    }
    return out;
}

float f32(const json& v) {
    return static_cast<float>(v.get<double>());
}

// One decoded packet (the documented decoder's dict) against the frames.csv row of the same frame.
void expect_packet_is_row(const json& p, const session::FrameRow& row,
                          const std::vector<std::string>& au_names) {
    SCOPED_TRACE("frame " + std::to_string(row.seq));
    EXPECT_EQ(p.at("frame_seq").get<std::uint64_t>(), row.seq);
    EXPECT_EQ(p.at("mono_ns").get<std::int64_t>(), row.mono_ns);
    EXPECT_EQ(p.at("real_ns").get<std::int64_t>(), row.real_ns);
    EXPECT_EQ(p.at("state").get<int>(), static_cast<int>(row.state));
    EXPECT_EQ(p.at("view_id").get<int>(), row.view);
    const double pose[6] = {row.rx, row.ry, row.rz, row.scale, row.tx, row.ty};
    const char* names[6] = {"rx", "ry", "rz", "scale", "tx", "ty"};
    for (int i = 0; i < 6; ++i) EXPECT_EQ(f32(p.at(names[i])), static_cast<float>(pose[i])) << names[i];
    ASSERT_EQ(p.at("au").size(), au_names.size());
    for (std::size_t i = 0; i < au_names.size(); ++i)
        EXPECT_EQ(f32(p.at("au").at(au_names[i])), row.au[i]) << au_names[i];
    EXPECT_EQ(f32(p.at("residual")), row.residual);
    EXPECT_EQ(p.at("iterations").get<int>(), row.iterations);
    ASSERT_TRUE(row.has_timecode);
    EXPECT_EQ(p.at("tc_hours").get<int>(), row.timecode.hours);
    EXPECT_EQ(p.at("tc_minutes").get<int>(), row.timecode.minutes);
    EXPECT_EQ(p.at("tc_seconds").get<int>(), row.timecode.seconds);
    EXPECT_EQ(p.at("tc_frames").get<int>(), row.timecode.frames);
    EXPECT_EQ(p.at("tc_flag").get<int>(), static_cast<int>(row.tc_flag));
    EXPECT_EQ(p.at("tc_drop_frame").get<int>(), 0);
    EXPECT_EQ(p.at("tc_label").get<std::uint32_t>(), *facecap::timecode_label(row.timecode, {25, 1, false}));
}

class FacecapdSchema : public test::DaemonTest {
  protected:
    static void SetUpTestSuite() { set_up_suite({{"every5", 0, 5 * kFrames, 5}}); }

    // A virtual-time take of the subset, smoothing off, UDP to `udp_port` (and Modbus to `modbus_port`).
    std::vector<session::FrameRow> run_take(const std::vector<std::string>& extra, session::RowsScan& scan,
                                            fs::path& dir) {
        std::vector<std::string> a = {"--virtual-time", "--set", "tracker.smoothing=none"};
        a.insert(a.end(), extra.begin(), extra.end());
        const fs::path sessions = tmp_.file("sessions");
        const auto run = test::run_command(args(sessions, subset("every5"), a), 600s);
        EXPECT_EQ(run.exit_code, 0) << run.output;
        const auto dirs = test::session_dirs(sessions);
        if (dirs.size() != 1) {
            ADD_FAILURE() << run.output;
            return {};
        }
        dir = dirs[0];
        auto rows = session::read_rows_file(dir / "frames.csv", &scan);
        EXPECT_EQ(rows.size(), static_cast<std::size_t>(kFrames));
        return rows;
    }
};

TEST_F(FacecapdSchema, PacketsDecodedThroughTheSchemaReproduceFramesCsv) {
    int udp_port = 0, modbus_port = 0;
    auto udp = start({kPython, kDocDecoder, "udp2", "--count", std::to_string(kFrames), "--lifetime", "300"},
                     tmp_.file("udp2.stderr"), udp_port);
    auto modbus = start({kPython, kPymodbusPeer, "tcp", "--port", "0", "--unit", "1", "--log",
                         tmp_.file("modbus.log"), "--slow-ms", "0", "--lifetime", "300"},
                        tmp_.file("modbus.stderr"), modbus_port);
    ASSERT_GT(udp_port, 0);
    ASSERT_GT(modbus_port, 0);
    session::RowsScan scan;
    fs::path dir;
    const auto rows = run_take(
        {"--set", "downstream.udp.enabled=true", "--set", "downstream.udp.port=" + std::to_string(udp_port),
         "--set", "downstream.modbus.enabled=true", "--set",
         "downstream.modbus.port=" + std::to_string(modbus_port), "--set",
         "downstream.modbus.timeout_ms=2000"},
        scan, dir);
    ASSERT_EQ(rows.size(), static_cast<std::size_t>(kFrames));
    for (const auto& r : rows) ASSERT_EQ(r.state, facecap::FrameState::Tracking) << r.seq;
    // Timecode at the camera's nominal 25 fps (virtual time): one label more per frame, never flagged.
    ASSERT_TRUE(scan.timecode_columns);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        ASSERT_TRUE(rows[i].has_timecode) << i;
        EXPECT_EQ(rows[i].tc_flag, facecap::TimecodeFlag::Ok) << i;
        if (i == 0) continue;
        const facecap::TimecodeRate rate{25, 1, false};  // +1 modulo a day (a take across midnight)
        EXPECT_EQ(*facecap::timecode_label(rows[i].timecode, rate),
                  (*facecap::timecode_label(rows[i - 1].timecode, rate) + 1) % rate.labels_per_day())
            << i;
    }
    const std::string summary = test::slurp(dir / "summary.json");
    EXPECT_NE(summary.find("\"timecode_repeated\": 0,"), std::string::npos) << summary;
    EXPECT_NE(summary.find("\"timecode_skipped\": 0,"), std::string::npos) << summary;
    EXPECT_NE(summary.find("\"clock_sync\": \""), std::string::npos) << summary;

    // The manifest names the schema; its file is the text whose CRC-32 is that id.
    const std::string schema_text = test::slurp(dir / "packet_schema.json");
    char id[16];
    std::snprintf(
        id, sizeof id, "%08x",
        static_cast<unsigned>(facecap::downstream::crc32_ieee(schema_text.data(), schema_text.size())));
    const std::string manifest = test::slurp(dir / "manifest.yaml");
    EXPECT_NE(manifest.find(std::string("schema_id: \"") + id + "\""), std::string::npos) << manifest;
    const json schema = json::parse(schema_text);
    EXPECT_EQ(schema.at("model").at("name"), "talking_face");
    EXPECT_EQ(schema.at("frame_rate").get<double>(), 25.0);
    EXPECT_EQ(schema.at("smoothing"), "none");
    EXPECT_EQ(schema.at("timecode").at("rate"), "25");
    EXPECT_NE(manifest.find("clock:\n  sync: \""), std::string::npos) << manifest;

    // UDP: the schema came first, then every packet; each decodes to its row.
    const std::string out = udp->read_all(120s);
    const auto schemas = tagged(out, "SCHEMA ");
    ASSERT_FALSE(schemas.empty()) << out;
    EXPECT_EQ(schemas[0], id);
    EXPECT_LT(out.find("SCHEMA "), out.find("PACKET ")) << "the schema datagram precedes the first packet";
    const auto packets = tagged(out, "PACKET ");
    ASSERT_EQ(packets.size(), rows.size()) << out;
    for (std::size_t i = 0; i < rows.size(); ++i)
        expect_packet_is_row(json::parse(packets[i]), rows[i], scan.au_names);

    // Modbus: every write is one whole packet at register 0; decoded offline with the take's schema file.
    const auto log = test::run_command(
        {kPython, kDocDecoder, "log2", tmp_.file("modbus.log"), (dir / "packet_schema.json").string()}, 60s);
    ASSERT_EQ(log.exit_code, 0) << log.output;
    const auto written = tagged(log.output, "PACKET ");
    ASSERT_EQ(written.size(), rows.size()) << log.output;
    for (std::size_t i = 0; i < rows.size(); ++i)
        expect_packet_is_row(json::parse(written[i]), rows[i], scan.au_names);
}

TEST_F(FacecapdSchema, VersionOneReceiverDecodesATakeSentWithVersionOne) {
    int udp_port = 0;
    auto udp = start({kPython, kDocDecoder, "udp", "--count", std::to_string(kFrames), "--lifetime", "300"},
                     tmp_.file("udp.stderr"), udp_port);
    ASSERT_GT(udp_port, 0);
    session::RowsScan scan;
    fs::path dir;
    const auto rows =
        run_take({"--set", "downstream.packet_version=1", "--set", "downstream.udp.enabled=true", "--set",
                  "downstream.udp.port=" + std::to_string(udp_port)},
                 scan, dir);
    ASSERT_EQ(rows.size(), static_cast<std::size_t>(kFrames));
    EXPECT_FALSE(fs::exists(dir / "packet_schema.json"));
    EXPECT_NE(test::slurp(dir / "manifest.yaml").find("packet:\n  version: \"1\""), std::string::npos);
    // The version-1 decoder's canonical line of each packet (floats as bit patterns) is the row's.
    const std::string out = udp->read_all(120s);
    std::vector<std::string> lines = tagged(out, "seq=");
    ASSERT_EQ(lines.size(), rows.size()) << out;
    auto bits = [](float v) {
        char b[12];
        std::snprintf(b, sizeof b, "%08x", std::bit_cast<std::uint32_t>(v));
        return std::string(b);
    };
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const auto& r = rows[i];
        std::string aus;
        for (float a : r.au) {  // appended in pieces: GCC 12 -O3 -Wrestrict misreads "," + std::string
            if (!aus.empty()) aus += ',';
            aus += bits(a);
        }
        const std::string want =
            std::to_string(r.seq) + " unit=0 session=1 mono=" + std::to_string(r.mono_ns) +
            " real=" + std::to_string(r.real_ns) + " state=tracking view=" + std::to_string(r.view) +
            " pose=" + bits(static_cast<float>(r.rx)) + "," + bits(static_cast<float>(r.ry)) + "," +
            bits(static_cast<float>(r.rz)) + "," + bits(static_cast<float>(r.scale)) + "," +
            bits(static_cast<float>(r.tx)) + "," + bits(static_cast<float>(r.ty)) + " aus=" + aus +
            " residual=" + bits(r.residual) + " iter=" + std::to_string(r.iterations);
        EXPECT_EQ(lines[i], want);
    }
}

}  // namespace
