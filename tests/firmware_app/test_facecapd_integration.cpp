// facecapd end to end on host-sim with a model trained in the fixture: a run that ends by itself, rows equal
// to `facecap track`, no drops at 25 fps, take metadata and Modbus control, SIGTERM, kill -9 and recovery,
// full disk.
#include <fcntl.h>
#include <modbus.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mount.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <mutex>
#include <thread>

#include "child_process.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/packet.hpp"
#include "facecap/control/control_socket.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecapd_harness.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

using test::hal_reply;
using test::kBoard;
using test::kFacecap;
using test::kFacecapd;
using test::UdpReceiver;

class Facecapd : public test::DaemonTest {
  protected:
    static void SetUpTestSuite() {
        set_up_suite({{"every5", 0, 500, 5},  // 100 frames
                      {"first50", 0, 50, 1},  // 2 s at 25 fps
                      {"first10", 0, 10, 1}});
    }
};

std::string summary_of(const fs::path& session) {
    return test::slurp(session / "summary.json");
}

double number(const std::string& json, const std::string& key) {
    const auto v = test::json_number(json, key);
    EXPECT_TRUE(v.has_value()) << "no " << key << " in " << json;
    return v.value_or(-1);
}

}  // namespace

TEST_F(Facecapd, CheckConfigLoadsTheModel) {
    const auto ok = test::run_command(args(tmp_.file("s"), subset("first10"), {"--check-config"}), 120s);
    EXPECT_EQ(ok.exit_code, 0) << ok.output;
    EXPECT_NE(ok.output.find("configuration OK"), std::string::npos) << ok.output;
    EXPECT_NE(ok.output.find("AUs AUV11"), std::string::npos) << ok.output;
    EXPECT_FALSE(fs::exists(tmp_.file("s")));  // nothing written

    const auto bad_init = test::run_command(
        args(tmp_.file("s"), subset("first10"), {"--check-config", "--init", "gsa:" + tmp_.file("none.gsa")}),
        120s);
    EXPECT_EQ(bad_init.exit_code, 1);
    EXPECT_NE(bad_init.output.find("none.gsa"), std::string::npos) << bad_init.output;
}

TEST_F(Facecapd, VirtualTimeRunEndsByItselfAndMatchesFacecapTrack) {
    const fs::path sessions = tmp_.file("sessions");
    UdpReceiver udp;
    const auto run = test::run_command(
        args(sessions, subset("every5"),
             {"--virtual-time", "--set", "tracker.max_iterations=20", "--set", "downstream.udp.enabled=true",
              "--set", "downstream.udp.port=" + std::to_string(udp.port())}),
        600s);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    EXPECT_NE(run.output.find("the sim script is done, state idle: exiting"), std::string::npos)
        << run.output;
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << run.output;
    const std::string manifest = test::slurp(dirs[0] / "manifest.yaml");
    EXPECT_NE(manifest.find("status: closed"), std::string::npos);
    EXPECT_NE(manifest.find("board: \"host-sim\""), std::string::npos);
    EXPECT_NE(manifest.find("unit: \"host_sim\""), std::string::npos);

    const std::string s = summary_of(dirs[0]);
    EXPECT_EQ(number(s, "frames_captured"), 100);
    EXPECT_EQ(number(s, "frames_tracked"), 100);
    EXPECT_EQ(number(s, "frames_dropped"), 0);
    EXPECT_EQ(number(s, "fps"), 25);  // virtual timestamps at the board's rate
    EXPECT_GT(number(s, "latency_ms_p50"), 0);
    EXPECT_GE(number(s, "latency_ms_p99"), number(s, "latency_ms_p50"));
    EXPECT_EQ(number(s, "error_frames"), 100);  // ground truth found for every frame
    EXPECT_LT(number(s, "error_mean"), 0.05);
    EXPECT_LE(number(s, "error_mean"), number(s, "error_max"));
    EXPECT_NE(s.find("\"udp\": {\"sent\": 100, \"lost\": 0}"), std::string::npos) << s;

    // Every packet arrived, in order, valid, tracking, for session 1. The datagrams are in the socket buffer
    // by now; on a loaded machine the receiver thread may still be draining it, so wait for it (bounded).
    for (auto deadline = std::chrono::steady_clock::now() + 20s;
         udp.packets().size() < 100u && std::chrono::steady_clock::now() < deadline;)
        std::this_thread::sleep_for(20ms);
    const auto packets = udp.packets();
    EXPECT_EQ(udp.bad(), 0);
    ASSERT_EQ(packets.size(), 100u);
    for (std::size_t i = 0; i < packets.size(); ++i) {
        EXPECT_EQ(packets[i].frame_seq, i);
        EXPECT_EQ(packets[i].session_id, 1u);
        EXPECT_EQ(packets[i].state, downstream::FrameState::Tracking);
        EXPECT_EQ(packets[i].au_count, 6);
    }

    // The same frames through `facecap track --init auto` (same model, same search, 20 iterations).
    const fs::path track_out = tmp_.file("track");
    const auto track = test::run_command(
        {kFacecap, "track", "--sequence", (fs::path(suite_dir_->path()) / "every5").string(), "--model",
         model_.string(), "--out", track_out.string(), "--init", "auto"},
        600s);
    ASSERT_EQ(track.exit_code, 0) << track.output;
    const auto rows = test::read_csv(dirs[0] / "frames.csv");
    const auto ref = test::read_csv(track_out / "params.csv");
    ASSERT_EQ(rows.size(), 100u);
    ASSERT_EQ(ref.size(), 100u);
    const std::vector<std::string> cols = {"rx",    "ry",   "rz",    "scale", "tx",   "ty",
                                           "AUV11", "AUV2", "AUV14", "AUV0",  "AUV3", "AUV5"};
    double worst = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const auto& r = rows[i];
        const auto& t = ref[i];
        ASSERT_EQ(r.at("stem"), t.at("image"));
        EXPECT_EQ(r.at("state"), "0");
        EXPECT_EQ(t.at("state"), "tracking");
        EXPECT_EQ(r.at("view"), t.at("view"));
        EXPECT_EQ(r.at("iterations"), t.at("iterations")) << r.at("stem");
        for (const auto& c : cols) {
            // params.csv has 6 decimals; frames.csv is exact.
            const double d = std::abs(std::stod(r.at(c)) - std::stod(t.at(c)));
            worst = std::max(worst, d);
            EXPECT_LE(d, 1e-6) << r.at("stem") << " " << c;
        }
        const double rr = std::stod(r.at("residual")), tr = std::stod(t.at("residual"));
        EXPECT_LE(std::abs(rr - tr), 1e-6 * std::abs(tr) + 1e-12) << r.at("stem");
    }
    std::printf("largest parameter difference to facecap track: %.3g\n", worst);

    // `facecap eval --session` scores the take (rows matched by stem, vertices from the manifest's bundle) as
    // `facecap eval --track` scores facecap track's folder, and as the daemon's own error measure did.
    const fs::path every5 = subset("every5").parent_path();
    const auto eval_s = test::run_command({kFacecap, "eval", "--sequence", every5.string(), "--session",
                                           dirs[0].string(), "--json", tmp_.file("session.json")},
                                          300s);
    ASSERT_EQ(eval_s.exit_code, 0) << eval_s.output;
    EXPECT_NE(eval_s.output.find("100 rows of " + (dirs[0] / "frames.csv").string() +
                                 " matched to the sequence by stem"),
              std::string::npos)
        << eval_s.output;
    const auto eval_t = test::run_command({kFacecap, "eval", "--sequence", every5.string(), "--track",
                                           track_out.string(), "--json", tmp_.file("track.json")},
                                          300s);
    ASSERT_EQ(eval_t.exit_code, 0) << eval_t.output;
    const std::string js = test::slurp(tmp_.file("session.json")), jt = test::slurp(tmp_.file("track.json"));
    EXPECT_EQ(number(js, "frames"), 100);
    EXPECT_EQ(number(js, "missing"), 0);
    EXPECT_NEAR(number(js, "mean"), number(jt, "mean"), 1e-6);
    EXPECT_NEAR(number(js, "max"), number(jt, "max"), 1e-6);
    EXPECT_NEAR(number(js, "mean"), number(s, "error_mean"), 1e-6);
}

// On the system clock the sim camera sleeps until each frame's time and facecapd drops the oldest waiting
// frame if tracking falls behind. Whether it does depends on the machine's load, so this checks what must
// hold whatever the speed (the no-drop figures at 25-120 fps are in docs/benchmarks.md, "Pipeline"; the
// virtual-time test above shows every frame tracked at 25 fps clock pacing).
TEST_F(Facecapd, RealTimeRunAccountsForEveryFrame) {
    const fs::path sessions = tmp_.file("sessions");
    const auto run = test::run_command(args(sessions, subset("first50"), {}), 300s);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u);
    const std::string s = summary_of(dirs[0]);
    // Every frame the camera delivered has a row: tracked, or dropped by the queue (state 3).
    EXPECT_EQ(number(s, "frames_captured") + number(s, "camera_dropped"), 50) << s;
    EXPECT_EQ(number(s, "frames_tracked") + number(s, "frames_dropped"), number(s, "frames_captured")) << s;
    EXPECT_GT(number(s, "frames_tracked"), 0) << s;
    EXPECT_EQ(number(s, "latency_samples"), number(s, "frames_tracked")) << s;
    const auto rows = test::read_csv(dirs[0] / "frames.csv");
    ASSERT_EQ(static_cast<double>(rows.size()), number(s, "frames_captured"));
    std::int64_t previous = -1;
    double dropped = 0;
    for (const auto& r : rows) {
        const std::int64_t seq = std::stoll(r.at("seq"));
        EXPECT_GT(seq, previous);
        previous = seq;
        // Timestamps at the board's 25 fps on CLOCK_MONOTONIC, whatever the delivery delay.
        const std::int64_t since_first = std::stoll(r.at("mono_ns")) - std::stoll(rows.front().at("mono_ns"));
        EXPECT_EQ(since_first % 40'000'000, 0);
        if (r.at("state") == "3") {
            ++dropped;
            EXPECT_EQ(r.at("latency_ms"), "");
        } else {
            EXPECT_EQ(r.at("state"), "0") << r.at("stem");
            EXPECT_GT(std::stod(r.at("latency_ms")), 0.0);  // done after capture, same clock
        }
    }
    EXPECT_EQ(dropped, number(s, "frames_dropped"));
    const std::string events = test::slurp(dirs[0] / "events.log");
    EXPECT_NE(events.find("free disk space before the take: "), std::string::npos) << events;
    EXPECT_NE(events.find("tracker initialised by the automatic search"), std::string::npos) << events;
    EXPECT_NE(run.output.find("free disk space before the take: "), std::string::npos);  // and on stderr
}

TEST_F(Facecapd, TakeMetadataModbusControlAndSigterm) {
    const fs::path sessions = tmp_.file("sessions");
    const int port = test::free_tcp_port();
    const fs::path sock = tmp_.file("control.sock");
    test::ChildProcess daemon(
        args(sessions, subset("every5"),
             {"--set", "gpio.sim.script=", "--set", "camera.sim.loop=true", "--set",
              "control.modbus.enabled=true", "--set", "control.modbus.port=" + std::to_string(port)}),
        tmp_.file("stderr.log"));
    // Wait for the control socket and the Modbus server.
    modbus_t* ctx = nullptr;
    const auto deadline = std::chrono::steady_clock::now() + 120s;
    while (std::chrono::steady_clock::now() < deadline) {
        if (fs::exists(sock)) {
            ctx = modbus_new_tcp("127.0.0.1", port);
            if (modbus_connect(ctx) == 0) break;
            modbus_free(ctx);
            ctx = nullptr;
        }
        std::this_thread::sleep_for(50ms);
    }
    ASSERT_NE(ctx, nullptr) << test::slurp(tmp_.file("stderr.log"));
    modbus_set_response_timeout(ctx, 2, 0);

    // Take 1: slate from the control socket, started and stopped over Modbus.
    const std::string reply = hal_reply(sock, "take scene=\"night, rain\" take=3 actor=Ana");
    EXPECT_EQ(reply, "ok scene=\"night, rain\" take=\"3\" actor=\"Ana\"");
    EXPECT_EQ(hal_reply(sock, "take mood=happy").rfind("error ", 0), 0u);
    ASSERT_EQ(
        modbus_write_register(ctx, downstream::control_reg::kCommand, downstream::control_reg::kCommandStart),
        1)
        << modbus_strerror(errno);
    EXPECT_EQ(
        modbus_write_register(ctx, downstream::control_reg::kCommand, downstream::control_reg::kCommandStart),
        -1)
        << "a second start must be refused";
    // Status registers while the take runs (the first frames wait for the start-up search).
    std::uint16_t status[22] = {};
    for (int i = 0; i < 1200; ++i) {
        ASSERT_EQ(modbus_read_input_registers(ctx, 0, 22, status), 22) << modbus_strerror(errno);
        if (status[downstream::status_reg::kFramesTracked + 1] > 0) break;
        std::this_thread::sleep_for(50ms);
    }
    EXPECT_EQ(status[downstream::status_reg::kRunning], 1);
    EXPECT_EQ(status[downstream::status_reg::kSessionId + 1], 1);
    EXPECT_GT(status[downstream::status_reg::kFramesTracked + 1], 0);
    EXPECT_EQ(status[downstream::status_reg::kModelCount], 1);
    EXPECT_NE(hal_reply(sock, "state").find("state=tracking"), std::string::npos);
    ASSERT_EQ(
        modbus_write_register(ctx, downstream::control_reg::kCommand, downstream::control_reg::kCommandStop),
        1);
    for (int i = 0; i < 200 && test::session_dirs(sessions).size() < 1; ++i)
        std::this_thread::sleep_for(50ms);
    for (int i = 0; i < 200 && hal_reply(sock, "state").find("state=idle") == std::string::npos; ++i)
        std::this_thread::sleep_for(50ms);

    // Take 2: slate over Modbus (one FC16 of 48 registers), started by the (socket) button, then SIGTERM.
    std::uint16_t text[48] = {};
    auto put = [&](int reg, const std::string& s) {
        for (std::size_t i = 0; i < s.size(); ++i)
            text[reg - 16 + static_cast<int>(i / 2)] |=
                static_cast<std::uint16_t>(static_cast<std::uint8_t>(s[i]) << (i % 2 == 0 ? 8 : 0));
    };
    put(downstream::control_reg::kScene, "kitchen");
    put(downstream::control_reg::kTake, "4");
    put(downstream::control_reg::kActor, "Bo");
    ASSERT_EQ(modbus_write_registers(ctx, downstream::control_reg::kScene, 48, text), 48);
    EXPECT_EQ(hal_reply(sock, "press"), "ok");
    for (int i = 0; i < 1200; ++i) {  // until take 2 has tracked frames
        ASSERT_EQ(modbus_read_input_registers(ctx, 0, 22, status), 22) << modbus_strerror(errno);
        if (status[downstream::status_reg::kSessionId + 1] == 2 &&
            status[downstream::status_reg::kFramesTracked + 1] > 0)
            break;
        std::this_thread::sleep_for(50ms);
    }
    EXPECT_EQ(status[downstream::status_reg::kSessionId + 1], 2);
    daemon.signal(SIGTERM);
    const auto code = daemon.wait(60s);
    modbus_close(ctx);
    modbus_free(ctx);
    ASSERT_TRUE(code.has_value());
    const std::string log = test::slurp(tmp_.file("stderr.log"));
    EXPECT_EQ(*code, 0) << log;
    EXPECT_NE(log.find("signal SIGTERM: ending the session"), std::string::npos) << log;

    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 2u) << log;
    const std::string m1 = test::slurp(dirs[0] / "manifest.yaml"),
                      m2 = test::slurp(dirs[1] / "manifest.yaml");
    EXPECT_NE(m1.find("status: closed"), std::string::npos);
    EXPECT_NE(m2.find("status: closed"), std::string::npos) << "SIGTERM must close the running take";
    EXPECT_EQ(test::yaml_quoted_value(m1, "scene:"), "night, rain");
    EXPECT_NE(m1.find("take: \"3\""), std::string::npos) << m1;
    EXPECT_EQ(test::yaml_quoted_value(m1, "actor:"), "Ana");
    EXPECT_EQ(test::yaml_quoted_value(m2, "scene:"), "kitchen");
    EXPECT_NE(m2.find("take: \"4\""), std::string::npos) << m2;
    EXPECT_EQ(test::yaml_quoted_value(m2, "actor:"), "Bo");
    EXPECT_GT(number(summary_of(dirs[0]), "frames_captured"), 0);
    EXPECT_GT(number(summary_of(dirs[1]), "frames_captured"), 0);
    EXPECT_NE(test::slurp(dirs[1] / "events.log").find("stop: control_stop from signal"), std::string::npos);
}

TEST_F(Facecapd, KillMinus9ThenRestartRecoversTheTake) {
    const fs::path sessions = tmp_.file("sessions");
    const fs::path all = test::data_dir() / "talking_face" / "images";
    {
        test::ChildProcess daemon(args(sessions, all, {}), tmp_.file("first.log"));
        // Until a good part of the take is on disk (about 2.4 s at 25 fps), then kill -9.
        const auto deadline = std::chrono::steady_clock::now() + 120s;
        std::size_t rows = 0;
        while (std::chrono::steady_clock::now() < deadline && rows < 60) {
            const auto dirs = test::session_dirs(sessions);
            if (!dirs.empty()) rows = test::read_csv(dirs[0] / "frames.csv").size();
            std::this_thread::sleep_for(20ms);
        }
        ASSERT_GE(rows, 60u) << test::slurp(tmp_.file("first.log"));
        daemon.signal(SIGKILL);
        ASSERT_EQ(daemon.wait(10s), 128 + SIGKILL);
    }
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u);
    // Complete rows the killed process left (a cut-off last line does not count).
    const std::string text = test::slurp(dirs[0] / "frames.csv");
    const std::size_t complete = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) - 1;
    EXPECT_NE(test::slurp(dirs[0] / "manifest.yaml").find("status: open"), std::string::npos);

    // The next start recovers it first, then runs its own (short) take.
    const auto again = test::run_command(args(sessions, subset("first10"), {"--virtual-time"}), 300s);
    ASSERT_EQ(again.exit_code, 0) << again.output;
    EXPECT_NE(again.output.find("recovery: 1 unclosed session(s)"), std::string::npos) << again.output;
    const auto after = test::session_dirs(sessions);
    ASSERT_EQ(after.size(), 2u);
    EXPECT_EQ(after[0], dirs[0]);
    EXPECT_NE(test::slurp(after[0] / "manifest.yaml").find("status: recovered"), std::string::npos);
    const std::string s = summary_of(after[0]);
    EXPECT_EQ(test::quoted_value(s, "\"status\":"), "recovered");
    EXPECT_EQ(number(s, "frames_captured"),
              static_cast<double>(complete));  // every row written survives kill -9
    const auto rows = test::read_csv(after[0] / "frames.csv");
    ASSERT_EQ(rows.size(), complete);
    for (std::size_t i = 1; i < rows.size(); ++i)
        EXPECT_GT(std::stoull(rows[i].at("seq")), std::stoull(rows[i - 1].at("seq")));
    EXPECT_NE(test::slurp(after[1] / "manifest.yaml").find("status: closed"), std::string::npos);
}

TEST_F(Facecapd, NoRoomForATakeIsTheErrorStateNotACrash) {
    const fs::path sessions = tmp_.file("sessions");
    const auto run = test::run_command(
        args(sessions, subset("first10"), {"--virtual-time", "--min-free-mib", "100000000"}), 300s);
    EXPECT_EQ(run.exit_code, 1) << run.output;  // ended in the error state (a runtime error)
    EXPECT_NE(run.output.find("disk full"), std::string::npos) << run.output;
    EXPECT_NE(run.output.find("free disk space before the take: "), std::string::npos) << run.output;
    EXPECT_TRUE(test::session_dirs(sessions).empty());
}

TEST_F(Facecapd, DiskFullingUpMidTakeClosesTheTakeWithTheError) {
    const fs::path mnt = tmp_.file("mnt");
    fs::create_directories(mnt);
    if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=1048576") != 0)
        GTEST_SKIP() << "cannot mount a 1 MiB tmpfs (" << std::strerror(errno) << ")";
    struct Unmount {
        fs::path p;
        ~Unmount() { ::umount2(p.c_str(), MNT_DETACH); }
    } unmount{mnt};
    // Frames recorded as Y4M (405 KiB each) fill 1 MiB within three frames.
    const auto run =
        test::run_command(args(mnt / "sessions", subset("first10"),
                               {"--virtual-time", "--min-free-mib", "0", "--set", "record.frames=y4m"}),
                          300s);
    EXPECT_EQ(run.exit_code, 1) << run.output;
    EXPECT_NE(run.output.find("recording failed"), std::string::npos) << run.output;
    const auto dirs = test::session_dirs(mnt / "sessions");
    ASSERT_EQ(dirs.size(), 1u) << run.output;
    EXPECT_NE(test::slurp(dirs[0] / "manifest.yaml").find("status: closed"), std::string::npos);
    const std::string s = summary_of(dirs[0]);
    const auto error = test::quoted_value(s, "\"error\":");
    ASSERT_TRUE(error.has_value()) << s;
    EXPECT_NE(error->find("frames.y4m: write failed"), std::string::npos) << s;  // names the file
}

// Issue 22 defect 5: a Y4M without a FRAME marker as the sim camera's source hung the daemon (the script's
// start waited for frame 0, the stop at the end started a take that never ended). It is refused at start-up,
// naming the file, before any take.
TEST_F(Facecapd, Y4mWithoutAFrameIsRefusedNamingTheFile) {
    const fs::path sessions = tmp_.file("sessions");
    const std::string y4m = tmp_.file("noframe.y4m");
    std::ofstream(y4m, std::ios::binary) << "YUV4MPEG2 W720 H576 F25:1 Ip A1:1 Cmono\nnot a frame\n";
    const auto run = test::run_command(args(sessions, y4m, {"--virtual-time"}), 60s);
    EXPECT_EQ(run.exit_code, 1) << run.output;
    EXPECT_NE(
        run.output.find(y4m + ": bad Y4M frame marker after frame 0 (expected FRAME, got 'not a frame')"),
        std::string::npos)
        << run.output;
    EXPECT_TRUE(test::session_dirs(sessions).empty());
}

namespace {

using test::wait_state;

std::vector<std::string> csv_lines(const fs::path& f) {
    std::vector<std::string> lines;
    const std::string s = test::slurp(f);
    for (std::size_t p = 0, q; (q = s.find('\n', p)) != std::string::npos; p = q + 1) lines.push_back(s.substr(p, q - p));
    return lines;
}

std::string file_crc(const fs::path& f) {
    const std::string bytes = test::slurp(f);
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08x",
                  static_cast<unsigned>(downstream::crc32_ieee(bytes.data(), bytes.size())));
    return buf;
}

}  // namespace

TEST_F(Facecapd, TrainingTakeOverTheSocketStoresTheSimCameraFramesLosslessly) {
    const fs::path sessions = tmp_.file("sessions");
    const fs::path sock = tmp_.file("control.sock");
    test::ChildProcess daemon(args(sessions, subset("every5"), {"--set", "gpio.sim.script=", "--set", "camera.sim.loop=true"}),
                              tmp_.file("stderr.log"));
    ASSERT_TRUE(wait_state(sock, "state=idle")) << test::slurp(tmp_.file("stderr.log"));
    EXPECT_EQ(hal_reply(sock, "train-take stop").rfind("refused no training take running", 0), 0u);
    EXPECT_EQ(hal_reply(sock, "train-take later").rfind("error train-take: expected start or stop", 0), 0u);
    EXPECT_EQ(hal_reply(sock, "train-take start"), "ok");
    EXPECT_TRUE(wait_state(sock, "kind=training"));
    EXPECT_EQ(hal_reply(sock, "train-take start").rfind("refused", 0), 0u);
    std::this_thread::sleep_for(1500ms);  // about 37 frames at 25 fps
    EXPECT_EQ(hal_reply(sock, "train-take stop"), "ok");
    ASSERT_TRUE(wait_state(sock, "state=idle", 60s));
    daemon.signal(SIGTERM);
    const auto code = daemon.wait(60s);
    ASSERT_TRUE(code.has_value());
    const std::string log = test::slurp(tmp_.file("stderr.log"));
    EXPECT_EQ(*code, 0) << log;

    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << log;
    const std::string m = test::slurp(dirs[0] / "manifest.yaml");
    EXPECT_NE(m.find("kind: training"), std::string::npos) << m;
    EXPECT_NE(m.find("status: closed"), std::string::npos) << m;
    EXPECT_NE(m.find("model_info:"), std::string::npos) << m;
    const auto rows = test::read_csv(dirs[0] / "frames.csv");
    const auto index = csv_lines(dirs[0] / "training/frames.csv");
    ASSERT_GE(rows.size(), 10u) << log;
    ASSERT_EQ(index.size(), rows.size() + 1) << "every frame of a training take is stored";
    EXPECT_EQ(index[0], "index,sequence,monotonic_ns,realtime_ns");
    // Decoded luma == the sim camera's frame (the JPEG decoded the same way), for every stored frame.
    hal::Y4mReader reader(dirs[0] / "training/frames.y4m");
    cv::Mat luma;
    std::size_t n = 0;
    while (reader.read(luma)) {
        ASSERT_LT(n, rows.size());
        unsigned long long i = 0, seq = 0;
        ASSERT_EQ(std::sscanf(index[n + 1].c_str(), "%llu,%llu", &i, &seq), 2);
        EXPECT_EQ(i, n);
        EXPECT_EQ(rows[n].at("seq"), std::to_string(seq));
        EXPECT_EQ(rows[n].at("state"), "4");
        const cv::Mat source = hal::read_luma(subset("every5") / (rows[n].at("stem") + ".jpg"));
        ASSERT_EQ(source.size(), luma.size());
        EXPECT_EQ(cv::norm(source, luma, cv::NORM_INF), 0.0) << rows[n].at("stem");
        ++n;
    }
    EXPECT_EQ(n, rows.size());
    EXPECT_EQ(number(summary_of(dirs[0]), "frames_not_tracked"), static_cast<double>(rows.size()));
}

TEST_F(Facecapd, ModelStoreListsSelectsRefusesAndTheManifestNamesTheModel) {
    const fs::path sessions = tmp_.file("sessions");
    const fs::path sock = tmp_.file("control.sock");
    const fs::path models = tmp_.file("models");
    fs::create_directories(models);
    fs::copy_file(model_, models / "ana.fcm");
    {
        // A bundle cut in half: the CRC/size check refuses it.
        const std::string bytes = test::slurp(model_);
        std::ofstream(models / "corrupt.fcm", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
        std::ofstream(models / "bad name.fcm") << "x";
    }
    const int port = test::free_tcp_port();
    test::ChildProcess daemon(
        args(sessions, subset("every5"),
             {"--set", "gpio.sim.script=", "--set", "camera.sim.loop=true", "--set", "control.modbus.enabled=true",
              "--set", "control.modbus.port=" + std::to_string(port)}),
        tmp_.file("stderr.log"));
    ASSERT_TRUE(wait_state(sock, "state=idle")) << test::slurp(tmp_.file("stderr.log"));
    modbus_t* ctx = modbus_new_tcp("127.0.0.1", port);
    ASSERT_EQ(modbus_connect(ctx), 0) << modbus_strerror(errno);
    modbus_set_response_timeout(ctx, 10, 0);

    // The start-up model (outside the folder) first, then the folder's valid names, sorted.
    const std::string start = model_.stem().string();
    EXPECT_EQ(hal_reply(sock, "models"), "ok active=" + start + " " + start + " ana corrupt");
    std::uint16_t reg[48] = {};
    auto text = [&](int first) {
        std::string s;
        for (int i = 0; i < 16; ++i)
            for (int shift : {8, 0})
                if (const char c = static_cast<char>((reg[first + i] >> shift) & 0xFF)) s += c;
        return s;
    };
    ASSERT_EQ(modbus_read_input_registers(ctx, 20, 3, reg), 3);
    EXPECT_EQ(reg[0], 3);  // MODEL_COUNT
    EXPECT_EQ(reg[1], 0);  // ACTIVE_MODEL
    EXPECT_EQ(reg[2], 0);  // TAKE_KIND
    ASSERT_EQ(modbus_read_input_registers(ctx, 32, 48, reg), 48);
    EXPECT_EQ(text(0), start);
    EXPECT_EQ(text(16), "ana");
    EXPECT_EQ(text(32), "corrupt");

    // Bad names and a corrupt bundle are refused with a reason; the previous model stays.
    EXPECT_NE(hal_reply(sock, "select-model ../x").find("starts with '.'"), std::string::npos);
    EXPECT_NE(hal_reply(sock, "select-model a/b").find("character '/'"), std::string::npos);
    EXPECT_NE(hal_reply(sock, "select-model").find("empty"), std::string::npos);
    EXPECT_NE(hal_reply(sock, "select-model " + std::string(40, 'm')).find("at most 32"), std::string::npos);
    EXPECT_NE(hal_reply(sock, "select-model zoe").find("no model 'zoe'"), std::string::npos);
    const std::string corrupt = hal_reply(sock, "select-model corrupt");
    EXPECT_EQ(corrupt.rfind("error model 'corrupt' refused, the current model stays: ", 0), 0u) << corrupt;
    EXPECT_NE(corrupt.find("corrupt.fcm"), std::string::npos) << corrupt;
    EXPECT_EQ(modbus_write_register(ctx, downstream::control_reg::kSelectModel, 2), -1) << "corrupt over Modbus";
    EXPECT_EQ(errno, EMBXSFAIL);
    EXPECT_EQ(modbus_write_register(ctx, downstream::control_reg::kSelectModel, 3), -1) << "no model 3";
    EXPECT_EQ(errno, EMBXILVAL);
    EXPECT_EQ(hal_reply(sock, "models").rfind("ok active=" + start + " ", 0), 0u);

    // Select ana over Modbus; the next take tracks with it and its manifest says so.
    ASSERT_EQ(modbus_write_register(ctx, downstream::control_reg::kSelectModel, 1), 1) << modbus_strerror(errno);
    for (int i = 0; i < 100; ++i) {
        ASSERT_EQ(modbus_read_input_registers(ctx, 21, 1, reg), 1);
        if (reg[0] == 1) break;
        std::this_thread::sleep_for(20ms);
    }
    EXPECT_EQ(reg[0], 1);
    EXPECT_EQ(hal_reply(sock, "models").rfind("ok active=ana ", 0), 0u);
    EXPECT_EQ(hal_reply(sock, "start"), "ok");
    ASSERT_TRUE(wait_state(sock, "frames_tracked=1"));
    EXPECT_EQ(hal_reply(sock, "stop"), "ok");
    ASSERT_TRUE(wait_state(sock, "state=idle", 60s));
    // And back to the start-up model over the socket.
    EXPECT_EQ(hal_reply(sock, "select-model " + start), "ok active=" + start + " (from the next take)");
    modbus_close(ctx);
    modbus_free(ctx);
    daemon.signal(SIGTERM);
    const auto code = daemon.wait(60s);
    ASSERT_TRUE(code.has_value());
    const std::string log = test::slurp(tmp_.file("stderr.log"));
    EXPECT_EQ(*code, 0) << log;
    EXPECT_NE(log.find("bad name.fcm: not offered"), std::string::npos) << log;

    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << log;
    const std::string m = test::slurp(dirs[0] / "manifest.yaml");
    EXPECT_NE(m.find("kind: track"), std::string::npos) << m;
    EXPECT_EQ(test::quoted_value(m, "model:"), (models / "ana.fcm").string()) << m;
    EXPECT_NE(m.find("model_info:\n  name: \"ana\""), std::string::npos) << m;
    EXPECT_NE(m.find("crc32: \"" + file_crc(models / "ana.fcm") + "\""), std::string::npos) << m;
    EXPECT_GT(number(summary_of(dirs[0]), "frames_tracked"), 0);
}

// Issue 17: a freshly installed unit (nothing at model.path, an empty model store) starts and says so (log,
// MODEL_STATE register, socket), refuses a tracking take clearly (press, socket, Modbus), and tracks once a
// model is copied into the store and selected.
TEST_F(Facecapd, StartsWithoutAModelRefusesATakeThenTracksOnceOneIsSelected) {
    const fs::path sessions = tmp_.file("sessions");
    const fs::path sock = tmp_.file("control.sock");
    const fs::path models = tmp_.file("models");
    fs::create_directories(models);
    const int port = test::free_tcp_port();
    test::ChildProcess daemon(
        args(sessions, subset("every5"),
             {"--set", "model.path=" + (models / "default.fcm").string(), "--set", "gpio.sim.script=", "--set",
              "camera.sim.loop=true", "--set", "control.modbus.enabled=true", "--set",
              "control.modbus.port=" + std::to_string(port)}),
        tmp_.file("stderr.log"));
    ASSERT_TRUE(wait_state(sock, "state=idle")) << test::slurp(tmp_.file("stderr.log"));
    const std::string how = "no model: copy <actor>.fcm into " + models.string() + " and select it";
    std::string log = test::slurp(tmp_.file("stderr.log"));
    EXPECT_NE(log.find("model none (" + (models / "default.fcm").string() + ": no such file)"), std::string::npos)
        << log;
    EXPECT_NE(log.find(how), std::string::npos) << log;
    modbus_t* ctx = modbus_new_tcp("127.0.0.1", port);
    ASSERT_EQ(modbus_connect(ctx), 0) << modbus_strerror(errno);
    modbus_set_response_timeout(ctx, 10, 0);
    std::uint16_t reg[4] = {};
    ASSERT_EQ(modbus_read_input_registers(ctx, downstream::status_reg::kModelCount, 4, reg), 4);
    EXPECT_EQ(reg[0], 0);       // MODEL_COUNT
    EXPECT_EQ(reg[1], 0xFFFF);  // ACTIVE_MODEL: none
    EXPECT_EQ(reg[3], downstream::status_reg::kModelStateNone);
    EXPECT_EQ(hal_reply(sock, "models"), "ok active=none");

    // The button, the socket and Modbus cannot start a tracking take; the unit stays idle, nothing recorded.
    EXPECT_EQ(hal_reply(sock, "press"), "ok");
    bool refused = false;
    for (int i = 0; i < 200 && !refused; ++i, std::this_thread::sleep_for(20ms))
        refused = test::slurp(tmp_.file("stderr.log")).find("button_press from socket refused: " + how) !=
                  std::string::npos;
    EXPECT_TRUE(refused) << test::slurp(tmp_.file("stderr.log"));
    const std::string start = hal_reply(sock, "start");
    EXPECT_EQ(start.rfind("refused state=idle ", 0), 0u) << start;
    EXPECT_NE(start.find(" model=none"), std::string::npos) << start;
    EXPECT_EQ(modbus_write_register(ctx, downstream::control_reg::kCommand, downstream::control_reg::kCommandStart),
              -1);
    EXPECT_EQ(errno, EMBXSFAIL);
    EXPECT_TRUE(test::session_dirs(sessions).empty());

    // A model copied into the store is offered and, once selected, tracks.
    fs::copy_file(model_, models / "ana.fcm");
    EXPECT_EQ(hal_reply(sock, "select-model ana"), "ok active=ana (from the next take)");
    for (int i = 0; i < 250; ++i) {
        ASSERT_EQ(modbus_read_input_registers(ctx, downstream::status_reg::kModelCount, 4, reg), 4);
        if (reg[0] == 1 && reg[3] == downstream::status_reg::kModelStateReady) break;
        std::this_thread::sleep_for(20ms);
    }
    EXPECT_EQ(reg[0], 1);  // MODEL_COUNT (rescanned every 2 s)
    EXPECT_EQ(reg[1], 0);  // ACTIVE_MODEL: ana
    EXPECT_EQ(reg[3], downstream::status_reg::kModelStateReady);
    EXPECT_EQ(hal_reply(sock, "state").find("model=none"), std::string::npos);
    EXPECT_EQ(hal_reply(sock, "press"), "ok");
    ASSERT_TRUE(wait_state(sock, "frames_tracked=1")) << test::slurp(tmp_.file("stderr.log"));
    EXPECT_EQ(hal_reply(sock, "press"), "ok");
    ASSERT_TRUE(wait_state(sock, "state=idle", 60s));
    modbus_close(ctx);
    modbus_free(ctx);
    daemon.signal(SIGTERM);
    const auto code = daemon.wait(60s);
    ASSERT_TRUE(code.has_value());
    log = test::slurp(tmp_.file("stderr.log"));
    EXPECT_EQ(*code, 0) << log;
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << log;
    EXPECT_EQ(test::quoted_value(test::slurp(dirs[0] / "manifest.yaml"), "model:"), (models / "ana.fcm").string());
    EXPECT_GT(number(summary_of(dirs[0]), "frames_tracked"), 0);
}

// Hardening issue, defect 12: the control socket's thread calls the controller, pipeline and model catalog.
// Commands keep arriving while SIGTERM takes the daemon down: the socket must stop before any of them is
// destroyed (under ASan a late command was a use after scope or free). Three shutdowns, two clients each.
TEST_F(Facecapd, ControlSocketCommandsRacingShutdownUseNoDestroyedObject) {
    const fs::path sock = tmp_.file("control.sock");
    for (int run = 0; run < 3; ++run) {
        const fs::path log = tmp_.file("stderr" + std::to_string(run) + ".log");
        test::ChildProcess daemon(args(tmp_.file("sessions"), subset("first10"),
                                       {"--set", "gpio.sim.script=", "--set", "camera.sim.loop=true"}),
                                  log.string());
        ASSERT_TRUE(wait_state(sock, "state=")) << test::slurp(log);
        std::atomic<bool> done{false};
        std::atomic<std::uint64_t> answered{0};
        auto client = [&](const std::string& command) {
            while (!done) {
                try {
                    if (!hal_reply(sock, command).empty()) ++answered;
                } catch (const std::exception&) {  // the socket is gone, or going
                }
            }
        };
        std::thread state_client(client, "state"), models_client(client, "models");
        while (answered < 20) std::this_thread::sleep_for(1ms);
        daemon.signal(SIGTERM);
        const auto code = daemon.wait(60s);
        done = true;
        state_client.join();
        models_client.join();
        const std::string out = test::slurp(log);
        ASSERT_EQ(code, std::optional<int>(0)) << out;
        EXPECT_EQ(out.find("AddressSanitizer"), std::string::npos) << out;
        EXPECT_EQ(out.find("runtime error"), std::string::npos) << out;
        EXPECT_NE(out.find("stopped after"), std::string::npos) << out;
        EXPECT_FALSE(fs::exists(sock)) << "the socket file outlived the daemon";
    }
}

// Takes off the unit (docs/daemon.md): --list-sessions names each take with its state, frames and fetch
// mark; the documented fetch (rsync of the take's folder, here from a local "unit" folder) copies it exactly;
// --mark-fetched records it; sessions.keep_free_mib then removes the fetched take, never the one not fetched.
TEST_F(Facecapd, TakesAreListedFetchedWithRsyncAndOnlyFetchedOnesPruned) {
    const fs::path sessions = tmp_.file("sessions"), host = tmp_.file("host");
    for (int i = 0; i < 2; ++i) {
        const auto run = test::run_command(args(sessions, subset("first10"), {"--virtual-time"}), 300s);
        ASSERT_EQ(run.exit_code, 0) << run.output;
    }
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 2u);
    const std::string first = dirs[0].filename().string(), second = dirs[1].filename().string();
    auto list = [&] {
        const auto r = test::run_command({kFacecapd, "--board", kBoard, "--sessions", sessions.string(),
                                          "--list-sessions"},
                                         60s);
        EXPECT_EQ(r.exit_code, 0) << r.output;
        return r.output;
    };
    const std::string before = list();
    for (const auto& id : {first, second})
        EXPECT_NE(before.find(id + std::string(40 - id.size(), ' ') + " closed     track          10"),
                  std::string::npos)
            << before;
    EXPECT_NE(before.find("2 take(s) in " + sessions.string()), std::string::npos) << before;
    EXPECT_NE(before.find("0 fetched"), std::string::npos) << before;

    // The fetch of docs/daemon.md, with a local path for unit:/var/lib/facecap/sessions.
    fs::create_directories(host);
    const auto rsync =
        test::run_command({"rsync", "-a", "--partial", (sessions / first).string(), host.string() + "/"}, 120s);
    ASSERT_EQ(rsync.exit_code, 0) << rsync.output;
    std::size_t files = 0;
    for (const auto& e : fs::recursive_directory_iterator(sessions / first)) {
        if (!e.is_regular_file()) continue;
        const fs::path copy = host / first / fs::relative(e.path(), sessions / first);
        EXPECT_EQ(test::slurp(copy), test::slurp(e.path())) << copy;
        ++files;
    }
    EXPECT_GE(files, 4u);  // manifest, frames.csv, events.log, summary.json, ...
    const auto mark = test::run_command(
        {kFacecapd, "--board", kBoard, "--sessions", sessions.string(), "--mark-fetched", first}, 60s);
    ASSERT_EQ(mark.exit_code, 0) << mark.output;
    const auto bad = test::run_command(
        {kFacecapd, "--board", kBoard, "--sessions", sessions.string(), "--mark-fetched", "../" + first}, 60s);
    EXPECT_EQ(bad.exit_code, 1) << bad.output;
    EXPECT_NE(bad.output.find("is not a session id"), std::string::npos) << bad.output;
    EXPECT_NE(list().find("1 fetched"), std::string::npos);

    // A goal no disk meets: at start the fetched take goes, the other stays, and so does the new take.
    const auto pruned = test::run_command(
        args(sessions, subset("first10"), {"--virtual-time", "--set", "sessions.keep_free_mib=1048576"}), 300s);
    ASSERT_EQ(pruned.exit_code, 0) << pruned.output;
    EXPECT_NE(pruned.output.find("retention: removed " + first), std::string::npos) << pruned.output;
    EXPECT_NE(pruned.output.find("were not fetched (sessions.prune_unfetched)"), std::string::npos)
        << pruned.output;
    EXPECT_FALSE(fs::exists(sessions / first));
    EXPECT_TRUE(fs::exists(sessions / second));
    EXPECT_EQ(test::session_dirs(sessions).size(), 2u);
}
