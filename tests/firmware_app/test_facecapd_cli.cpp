// facecapd's command line: bad board files, overrides, models and flags give exit 1 and name the problem.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "child_process.hpp"
#include "facecap/hal/image_io.hpp"
#include "test_facecapd_util.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

const std::string kFacecapd = FACECAP_FACECAPD;

// A sim board on one generated frame, with `extra` lines appended at the top level.
struct SimBoard {
    test::TempDir dir;
    std::string path = dir.file("board.yaml");
    explicit SimBoard(const std::string& model, const std::string& extra = "") {
        fs::create_directories(dir.file("frames"));
        hal::write_pgm(dir.file("frames") + "/f_00000.pgm", cv::Mat(64, 64, CV_8UC1, cv::Scalar(90)));
        std::ofstream f(path);
        f << "%YAML:1.0\n---\nunit:\n  id: t-1\ncamera:\n  backend: sim\n  width: 64\n  height: 64\n  fps: "
             "25\n"
          << "  sim:\n    path: \"" << dir.file("frames") << "\"\ngpio:\n  backend: sim\n  sim:\n"
          << "    script: \"start@frame:0, stop@end\"\nmodel:\n  path: \"" << model << "\"\n"
          << "control:\n  modbus:\n    enabled: false\nsessions:\n  dir: \"" << dir.file("sessions") << "\"\n"
          << extra;
    }
};

test::CommandResult facecapd(const std::vector<std::string>& a) {
    std::vector<std::string> argv = {kFacecapd};
    argv.insert(argv.end(), a.begin(), a.end());
    return test::run_command(argv, 60s);
}

}  // namespace

// Exit codes (docs/architecture.md): 0 ok, 1 runtime error, 2 usage error.
TEST(FacecapdCli, BoardFileIsRequired) {
    const auto r = facecapd({});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.output.find("--board"), std::string::npos) << r.output;
    EXPECT_EQ(facecapd({"--board"}).exit_code, 2);
    EXPECT_EQ(facecapd({"--bogus"}).exit_code, 2);
}

TEST(FacecapdCli, VersionIsTheProjectVersion) {
    const auto r = facecapd({"--version"});
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.output.find("facecapd " FACECAP_VERSION "\n"), std::string::npos) << r.output;
    EXPECT_EQ(facecapd({"--help"}).exit_code, 0);
}

TEST(FacecapdCli, MissingBoardFileIsNamed) {
    const auto r = facecapd({"--board", "/nonexistent/board.yaml", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("/nonexistent/board.yaml"), std::string::npos) << r.output;
}

TEST(FacecapdCli, UnknownKeyAndBadOverrideAreNamed) {
    SimBoard b("/nonexistent/model.fcm", "tracker:\n  warp_speed: 9\n");
    auto r = facecapd({"--board", b.path, "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("tracker.warp_speed"), std::string::npos) << r.output;

    SimBoard good("/nonexistent/model.fcm");
    r = facecapd({"--board", good.path, "--set", "camera.fps=fast", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("camera.fps"), std::string::npos) << r.output;
    r = facecapd({"--board", good.path, "--set", "no_equals_sign", "--check-config"});
    EXPECT_EQ(r.exit_code, 1) << r.output;
}

TEST(FacecapdCli, MissingOrDamagedModelIsNamed) {
    // No model yet (a freshly installed unit): the daemon would start and wait for one.
    SimBoard missing("/nonexistent/model.fcm");
    auto r = facecapd({"--board", missing.path, "--check-config", "--offline"});
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("no model installed (model.path /nonexistent/model.fcm: no such file): the daemon will "
                            "start and wait for one"),
              std::string::npos)
        << r.output;

    test::TempDir d;
    {
        std::ofstream f(d.file("bad.fcm"), std::ios::binary);
        f << "this is not a model bundle";
    }
    SimBoard damaged(d.file("bad.fcm"));
    r = facecapd({"--board", damaged.path, "--check-config", "--offline"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("model      FAILED      model.path: " + d.file("bad.fcm")), std::string::npos) << r.output;
    EXPECT_EQ(facecapd({"--board", damaged.path, "--check-config"}).exit_code, 1);
    // Not only --check-config: a normal start refuses the same way, before touching the sessions folder.
    r = facecapd({"--board", damaged.path});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_FALSE(fs::exists(damaged.dir.file("sessions")));
}

TEST(FacecapdCli, OfflineNeedsCheckConfig) {
    SimBoard b("/nonexistent/model.fcm");
    const auto r = facecapd({"--board", b.path, "--offline"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.output.find("--check-config"), std::string::npos) << r.output;
}

TEST(FacecapdCli, FlagsAreChecked) {
    SimBoard b("/nonexistent/model.fcm");
    auto r = facecapd({"--board", b.path, "--init", "landmarks", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("--init"), std::string::npos) << r.output;
    // The board's own keys for the same settings are checked too (file and key named).
    r = facecapd({"--board", b.path, "--set", "tracker.init=landmarks", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("tracker.init: 'landmarks': expected auto, mean or gsa:FILE"), std::string::npos)
        << r.output;
    r = facecapd({"--board", b.path, "--set", "gpio.button.long_press_ms=50", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("gpio.button.long_press_ms"), std::string::npos) << r.output;
    r = facecapd({"--board", b.path, "--set", "sessions.min_free_mib=-1", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("sessions.min_free_mib"), std::string::npos) << r.output;
    r = facecapd({"--board", b.path, "--frame-queue", "0"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.output.find("frame-queue"), std::string::npos) << r.output;
    // Virtual time only for the sim devices.
    r = facecapd({"--board", std::string(FACECAP_SOURCE_DIR) + "/board/boards/rpi4.yaml", "--virtual-time",
                  "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("--virtual-time needs the sim camera"), std::string::npos) << r.output;
    r = facecapd({"--board", b.path, "--set", "camera.sim.path=/nonexistent/frames", "--check-config"});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("camera.sim.path: /nonexistent/frames"), std::string::npos) << r.output;
}
