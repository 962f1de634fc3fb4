// A lens-calibration take end to end (issue 18 item 4): the host-sim camera plays chessboard frames rendered
// through a known distorted lens, a training take records them losslessly on the unit, and
// `facecap calibrate --session` recovers the lens from the take within the stated tolerances.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "chessboard_render.hpp"
#include "child_process.hpp"
#include "facecap/board/calibration.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecapd_harness.hpp"
#include "test_data.hpp"
#include "test_facecapd_util.hpp"

using namespace facecap;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

using test::hal_reply;
using test::kFacecap;
using test::wait_state;

class CalibrationTake : public test::DaemonTest {
  protected:
    static void SetUpTestSuite() { set_up_suite({}); }
};

TEST_F(CalibrationTake, ATrainingTakeOfChessboardFramesCalibratesTheLens) {
    const board::Calibration truth = test::true_camera();
    const fs::path frames = tmp_.file("chessboard");
    fs::create_directories(frames);
    for (const auto& [name, f] : test::rendered_views(truth)) hal::write_pgm(frames / (name + ".pgm"), f);

    const fs::path sessions = tmp_.file("sessions"), sock = tmp_.file("control.sock");
    test::ChildProcess daemon(args(sessions, frames,
                                   {"--set", "gpio.sim.script=", "--set", "camera.sim.loop=true", "--set",
                                    "camera.width=640", "--set", "camera.height=480"}),
                              tmp_.file("stderr.log"));
    ASSERT_TRUE(wait_state(sock, "state=idle")) << test::slurp(tmp_.file("stderr.log"));
    ASSERT_EQ(hal_reply(sock, "train-take start"), "ok");
    EXPECT_TRUE(wait_state(sock, "kind=training"));
    std::this_thread::sleep_for(1200ms);  // about 30 frames at 25 fps: every view twice or more
    ASSERT_EQ(hal_reply(sock, "train-take stop"), "ok");
    ASSERT_TRUE(wait_state(sock, "state=idle", 60s));
    daemon.signal(SIGTERM);
    ASSERT_TRUE(daemon.wait(60s).has_value());
    const auto dirs = test::session_dirs(sessions);
    ASSERT_EQ(dirs.size(), 1u) << test::slurp(tmp_.file("stderr.log"));

    const fs::path out = tmp_.file("camera.yaml");
    const auto run = test::run_command({kFacecap, "calibrate", "--session", dirs[0].string(), "--board",
                                        "9x6", "--square-mm", "30", "--out", out.string()},
                                       300s);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    EXPECT_NE(run.output.find("frames with the 9x6 chessboard"), std::string::npos) << run.output;
    const board::Calibration got = board::import_opencv_calibration(out);
    EXPECT_EQ(got.image_size, truth.image_size);
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(got.fc[i], truth.fc[i], 0.005 * truth.fc[i]) << "fc" << i << "\n" << run.output;
        EXPECT_NEAR(got.cc[i], truth.cc[i], 2.0) << "cc" << i;
    }
    EXPECT_NEAR(got.kc[0], truth.kc[0], 0.01) << "k1";
    EXPECT_NEAR(got.kc[1], truth.kc[1], 0.03) << "k2";

    // A take without recorded frames is refused naming what is missing.
    const fs::path empty = tmp_.file("no_frames");
    fs::create_directories(empty);
    fs::copy_file(dirs[0] / "manifest.yaml", empty / "manifest.yaml");
    const auto refused = test::run_command(
        {kFacecap, "calibrate", "--session", empty.string(), "--out", tmp_.file("x.yaml")}, 60s);
    EXPECT_EQ(refused.exit_code, 1) << refused.output;
    EXPECT_NE(refused.output.find("the take has no recorded frames"), std::string::npos) << refused.output;
}

}  // namespace
