// facecapd with `camera.backend: libcamera` against libcamera's virtual camera (libcamera >= 0.4, the trixie
// stage), on tests/firmware_app/boards/virtual-camera.yaml: Talking Face frames 0-499 played as NV12 at 25 fps
// (camera.paced), every frame tracked and recorded, scored by `facecap eval --session` within 0.002 of the same
// take through the sim camera; three takes in one run; a camera that goes away mid-take (in process: the
// camera's `disconnected` signal) is the error state with the take closed and every captured frame recorded.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include <libcamera/camera.h>

#include "child_process.hpp"
#include "controller.hpp"
#include "facecap/hal/camera.hpp"
#include "facecap/hal/clock.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/hal/internal/libcamera_backend.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "facecap/hal/sim_timeline.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecapd_harness.hpp"
#include "model_store.hpp"
#include "pipeline.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"
#include "virtual_camera.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kVirtualBoard = std::string(FACECAP_SOURCE_DIR) + "/tests/firmware_app/boards/virtual-camera.yaml";
constexpr int kFrames = 500;

constexpr auto* number = &test::required_number;

// Talking Face frames 0-499 numbered 0.jpg.. for the virtual camera, the same frames as a sequence folder for
// the sim camera and `facecap eval`, and the tests' model.
class FacecapdLibcamera : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        if (!fs::exists(test::data_dir() / "talking_face/images/franck_00499.jpg")) return;
        suite_dir_ = new test::TempDir();
        const fs::path data = test::data_dir() / "talking_face";
        model_ = test::cached_model(data);
        test::make_sequence_subset(data, sequence(), 0, kFrames, 1);
        std::vector<fs::path> images;
        for (int i = 0; i < kFrames; ++i) {
            char stem[32];
            std::snprintf(stem, sizeof stem, "franck_%05d.jpg", i);
            images.push_back(data / "images" / stem);
        }
        test::number_frames(images, numbered());
    }
    static void TearDownTestSuite() {
        delete suite_dir_;
        suite_dir_ = nullptr;
    }
    void SetUp() override {
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00499.jpg");
        ASSERT_TRUE(fs::exists(model_)) << model_;
        camera_ = std::make_unique<test::VirtualCameraConfig>(numbered());
    }
    void TearDown() override { camera_.reset(); }

    static fs::path sequence() { return fs::path(suite_dir_->path()) / "first500"; }
    static fs::path numbered() { return fs::path(suite_dir_->path()) / "numbered"; }

    // facecapd on `board` with the tests' model, a private socket and model store, and `extra` arguments.
    std::vector<std::string> args(const std::string& board, const fs::path& sessions,
                                  const std::vector<std::string>& extra) const {
        std::vector<std::string> a = {FACECAP_FACECAPD, "--board", board, "--sessions", sessions.string(),
                                      "--set", "model.path=" + model_.string(),
                                      "--set", "gpio.sim.socket=" + tmp_.file("control.sock"),
                                      "--set", "models.dir=" + tmp_.file("models")};
        a.insert(a.end(), extra.begin(), extra.end());
        return a;
    }
    // `facecap eval --session` of a session over the first 500 frames: the mean error.
    static double eval_session(const fs::path& session, const fs::path& json, const std::string& matched_by) {
        const auto r = test::run_command({FACECAP_CLI, "eval", "--sequence", sequence().string(), "--session",
                                          session.string(), "--json", json.string()},
                                         300s);
        EXPECT_EQ(r.exit_code, 0) << r.output;
        EXPECT_NE(r.output.find("matched to the sequence by " + matched_by), std::string::npos) << r.output;
        const std::string j = test::slurp(json);
        EXPECT_EQ(number(j, "frames"), kFrames) << j.substr(0, 300);
        EXPECT_EQ(number(j, "missing"), 0) << j.substr(0, 300);
        return number(j, "mean");
    }

    static inline test::TempDir* suite_dir_ = nullptr;
    static inline fs::path model_;
    test::TempDir tmp_;
    std::unique_ptr<test::VirtualCameraConfig> camera_;
};

}  // namespace

TEST_F(FacecapdLibcamera, TalkingFaceThroughTheVirtualCameraScoresAsTheSimCamera) {
    const fs::path sessions = tmp_.file("libcamera");
    const auto run = test::run_command(args(kVirtualBoard, sessions, {}), 600s);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    EXPECT_NE(run.output.find("ready: camera libcamera Virtual0 720x576"), std::string::npos) << run.output;
    EXPECT_NE(run.output.find("camera: end of stream"), std::string::npos) << run.output;
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << run.output;
    const std::string manifest = test::slurp(dirs[0] / "manifest.yaml");
    EXPECT_NE(manifest.find("status: closed"), std::string::npos) << manifest;
    EXPECT_NE(manifest.find("device: \"libcamera Virtual0\""), std::string::npos) << manifest;

    // Every frame the camera played has a tracked row, in order, none dropped by the camera or the queue.
    const std::string s = test::slurp(dirs[0] / "summary.json");
    EXPECT_EQ(number(s, "frames_captured"), kFrames) << s;
    EXPECT_EQ(number(s, "frames_dropped"), 0) << s;
    EXPECT_EQ(number(s, "camera_dropped"), 0) << s;
    EXPECT_EQ(number(s, "frames_tracked") + number(s, "frames_lost") + number(s, "frames_recovering"), kFrames) << s;
    // Paced: timestamps at no more than camera.fps (a loaded machine may deliver slower, never faster).
    EXPECT_LE(number(s, "fps"), 25.5) << s;
    const auto rows = session::read_rows_file(dirs[0] / "frames.csv");
    ASSERT_EQ(rows.size(), static_cast<std::size_t>(kFrames));
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(rows[i].seq, i);
        EXPECT_NE(rows[i].state, session::FrameState::Dropped) << i;
    }

    // The same frames through the sim camera (virtual time: every frame tracked), same board defaults.
    const fs::path sim_sessions = tmp_.file("sim");
    const auto sim = test::run_command(
        args(test::kBoard, sim_sessions,
             {"--virtual-time", "--set", "camera.sim.path=" + (sequence() / "images").string(), "--set",
              "downstream.modbus.enabled=false", "--set", "downstream.udp.enabled=false", "--set",
              "control.modbus.enabled=false"}),
        600s);
    ASSERT_EQ(sim.exit_code, 0) << sim.output;
    const auto sim_dirs = test::session_dirs(sim_sessions);
    ASSERT_EQ(sim_dirs.size(), 1u) << sim.output;

    // Scored against the ground truth: the libcamera take by frame number, the sim take by stem.
    const double libcamera_mean = eval_session(dirs[0], tmp_.file("libcamera.json"), "frame number (seq)");
    const double sim_mean = eval_session(sim_dirs[0], tmp_.file("sim.json"), "stem");
    std::printf("Talking Face 0-499, mean error: libcamera virtual camera %.5f, sim camera %.5f (difference %.5f); "
                "libcamera take %.2f fps, latency p50 %.2f ms, p99 %.2f ms\n",
                libcamera_mean, sim_mean, libcamera_mean - sim_mean, number(s, "fps"), number(s, "latency_ms_p50"),
                number(s, "latency_ms_p99"));
    EXPECT_LT(libcamera_mean, 0.05);
    EXPECT_NEAR(libcamera_mean, sim_mean, 0.002);
}

// Three takes in one run of the daemon on the same libcamera camera: each closed, with its own frames.
TEST_F(FacecapdLibcamera, ThreeTakesOnOneCamera) {
    const fs::path sessions = tmp_.file("sessions");
    const auto run = test::run_command(
        args(kVirtualBoard, sessions,
             {"--set", "camera.max_frames=180", "--set",
              "gpio.sim.script=start@frame:0, stop@frame:40, start@frame:70, stop@frame:110, start@frame:140, "
              "stop@end"}),
        300s);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 3u) << run.output;
    const std::uint64_t first[] = {0, 70, 140};
    for (std::size_t t = 0; t < 3; ++t) {
        EXPECT_NE(test::slurp(dirs[t] / "manifest.yaml").find("status: closed"), std::string::npos) << t;
        const auto rows = session::read_rows_file(dirs[t] / "frames.csv");
        ASSERT_EQ(rows.size(), 40u) << "take " << t << "\n" << run.output;
        for (std::size_t i = 0; i < rows.size(); ++i) {
            EXPECT_EQ(rows[i].seq, first[t] + i) << "take " << t;
            EXPECT_NE(rows[i].state, session::FrameState::Dropped) << t << "/" << i;
        }
    }
}

// The camera goes away mid-take (libcamera's `disconnected` signal, in this process): the controller is in
// the error state with the reason, the take is closed, and every frame captured before is a row on disk.
TEST_F(FacecapdLibcamera, ACameraGoneMidTakeIsTheErrorStateAndTheTakeKeepsItsFrames) {
    hal::SystemClock clock;
    hal::CameraOptions co;
    co.device = "Virtual0";
    co.frame_step = 4;
    co.request_rate_hz = 100;
    // The sim GPIO presses start once the first frame arrives: the board factory's SimTimeline link.
    auto timeline = std::make_shared<hal::SimTimeline>();
    auto camera = hal::announce_frames(hal::create_camera("libcamera", co), timeline);
    hal::CameraConfig cc;
    cc.width = 720;
    cc.height = 576;
    cc.fps = 25;
    cc.pixel_format = hal::PixelFormat::nv12;
    camera->configure(cc);
    hal::GpioOptions go;
    go.clock = &clock;
    go.sim_script = "start@frame:0";
    go.sim_timeline = timeline;
    auto gpio = hal::make_sim_gpio(go);

    std::mutex mu;
    std::vector<std::string> log;
    auto log_line = [&](const std::string& l) {
        std::lock_guard lock(mu);
        log.push_back(l);
    };
    auto logged = [&](const std::string& what) {
        std::lock_guard lock(mu);
        for (const auto& l : log)
            if (l.find(what) != std::string::npos) return true;
        return false;
    };
    daemon::ControllerOptions ko;
    ko.sessions_root = tmp_.file("sessions");
    ko.unit = "test";
    ko.clock = &clock;
    ko.log = log_line;
    daemon::Controller controller(ko);
    daemon::ModelSlot model("talking_face", model_, daemon::TrackingOptions{});
    daemon::PipelineOptions po;
    po.frame_queue_capacity = 16;
    po.sessions_root = ko.sessions_root;
    po.info.unit = "test";
    po.info.board = "virtual-camera";
    po.recorder.mono_clock = [&clock] { return clock.monotonic_ns(); };
    po.recorder.real_clock = [&clock] { return clock.realtime_ns(); };
    po.log = log_line;
    daemon::Pipeline pipeline(po, *camera, *gpio, clock, controller, model, nullptr, {});
    pipeline.start();

    // Until a good part of the take is on disk (the recorder syncs every 25 rows), then unplug.
    fs::path dir;
    std::size_t on_disk = 0;
    for (auto deadline = std::chrono::steady_clock::now() + 120s;
         on_disk < 50 && std::chrono::steady_clock::now() < deadline; std::this_thread::sleep_for(20ms)) {
        const auto dirs = test::session_dirs(ko.sessions_root);
        if (dirs.empty()) continue;
        dir = dirs[0];
        on_disk = session::read_rows_file(dir / "frames.csv").size();
    }
    ASSERT_GE(on_disk, 50u);
    hal::internal::libcamera_manager()->get("Virtual0")->disconnected.emit();
    for (auto deadline = std::chrono::steady_clock::now() + 60s;
         pipeline.takes_closed() == 0 && std::chrono::steady_clock::now() < deadline;)
        std::this_thread::sleep_for(20ms);
    EXPECT_EQ(controller.state(), session::SessionState::Error);
    EXPECT_EQ(pipeline.takes_closed(), 1u);
    // The camera is restarted a second later; the error state stays until it is cleared.
    for (auto deadline = std::chrono::steady_clock::now() + 10s;
         !logged("camera: restarted") && std::chrono::steady_clock::now() < deadline;)
        std::this_thread::sleep_for(20ms);
    pipeline.stop();
    const std::string reason = "camera disconnected: libcamera camera Virtual0 disconnected";
    EXPECT_TRUE(logged(reason)) << [&] {
        std::string all;
        for (const auto& l : log) all += l + "\n";
        return all;
    }();
    EXPECT_TRUE(logged("camera: restarted"));
    EXPECT_EQ(controller.state(), session::SessionState::Error);

    ASSERT_FALSE(dir.empty());
    EXPECT_NE(test::slurp(dir / "manifest.yaml").find("status: closed"), std::string::npos);
    const std::string events = test::slurp(dir / "events.log");
    EXPECT_NE(events.find("stop: fault: " + reason), std::string::npos) << events;
    const auto summary = pipeline.last_summary();
    ASSERT_TRUE(summary.has_value());
    const auto rows = session::read_rows_file(dir / "frames.csv");
    EXPECT_GE(rows.size(), on_disk);
    EXPECT_EQ(summary->frames_captured, rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].seq, i) << "a captured frame is missing";
    std::printf("unplugged after %zu rows on disk: take closed with %zu rows\n", on_disk, rows.size());
}
