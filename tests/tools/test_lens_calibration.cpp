// `facecap calibrate` (issue 18 item 4) on chessboard frames rendered with a known camera and lens
// distortion: the recovered fc, cc and kc are within stated tolerances, the YAML is what the board file
// imports, and frames without a chessboard are refused naming them.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "chessboard_render.hpp"
#include "facecap/board/calibration.hpp"
#include "facecap/hal/image_io.hpp"
#include "lens_calibration.hpp"

namespace facecap::tools {
namespace {

namespace fs = std::filesystem;

using test::rendered_views;
using test::true_camera;

class LensCalibrationTest : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        frames_ = new std::vector<std::pair<std::string, cv::Mat>>(rendered_views(true_camera()));
    }
    static void TearDownTestSuite() {
        delete frames_;
        frames_ = nullptr;
    }
    static inline std::vector<std::pair<std::string, cv::Mat>>* frames_ = nullptr;
    fs::path dir_ =
        fs::temp_directory_path() /
        ("facecap_lens_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    void SetUp() override { fs::create_directories(dir_); }
    void TearDown() override { fs::remove_all(dir_); }
};

// Tolerances (stated in docs/hal.md "Calibrating the lens"): fc 0.5 %, cc 2 px, k1 0.01, k2 0.03, p1 p2
// 0.001.
void expect_within_tolerances(const board::Calibration& got, const board::Calibration& want) {
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(got.fc[i], want.fc[i], 0.005 * want.fc[i]) << "fc" << i;
        EXPECT_NEAR(got.cc[i], want.cc[i], 2.0) << "cc" << i;
    }
    EXPECT_NEAR(got.kc[0], want.kc[0], 0.01) << "k1";
    EXPECT_NEAR(got.kc[1], want.kc[1], 0.03) << "k2";
    EXPECT_NEAR(got.kc[2], want.kc[2], 0.001) << "p1";
    EXPECT_NEAR(got.kc[3], want.kc[3], 0.001) << "p2";
}

TEST_F(LensCalibrationTest, RecoversARenderedCameraWithinTolerances) {
    const LensCalibration r = calibrate_lens(*frames_, Chessboard{{9, 6}, 30});
    EXPECT_EQ(r.used.size(), 12u);
    EXPECT_LT(r.rms_px, 0.25);  // 2x2-supersampled renders: about 0.11 px
    const board::Calibration& c = r.calibration;
    std::printf("recovered fc [%.3f %.3f] cc [%.3f %.3f] kc [%.5f %.5f %.5f %.5f %.5f] rms %.4f\n", c.fc[0],
                c.fc[1], c.cc[0], c.cc[1], c.kc[0], c.kc[1], c.kc[2], c.kc[3], c.kc[4], r.rms_px);
    expect_within_tolerances(c, true_camera());
    EXPECT_EQ(c.image_size, cv::Size(640, 480));

    // The YAML is what a board file's calibration.file imports.
    write_opencv_calibration(dir_ / "camera.yaml", r);
    const board::Calibration back = board::import_opencv_calibration(dir_ / "camera.yaml");
    EXPECT_EQ(back.image_size, c.image_size);
    for (int i = 0; i < 2; ++i) {
        EXPECT_DOUBLE_EQ(back.fc[i], c.fc[i]);
        EXPECT_DOUBLE_EQ(back.cc[i], c.cc[i]);
    }
    for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(back.kc[i], c.kc[i]);
}

TEST_F(LensCalibrationTest, TheCommandWritesTheBoardsCalibrationFromAFolderOfFrames) {
    for (const auto& [name, f] : *frames_) hal::write_pgm(dir_ / (name + ".pgm"), f);
    const fs::path out = dir_ / "camera.yaml";
    const std::string cmd = std::string(FACECAP_CLI) + " calibrate --images " + dir_.string() +
                            " --board 9x6 --square-mm 30 --out " + out.string() + " 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string output;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) output += buf;
    const int status = ::pclose(p);
    ASSERT_EQ(WEXITSTATUS(status), 0) << output;
    const std::string said = "calibrate: 12 of 12 frames with the 9x6 chessboard, RMS reprojection error ";
    const auto at = output.find(said);
    ASSERT_NE(at, std::string::npos) << output;
    EXPECT_LT(std::stod(output.substr(at + said.size())), 0.25) << output;
    EXPECT_NE(output.find("calibration.kc: ["), std::string::npos) << output;
    expect_within_tolerances(board::import_opencv_calibration(out), true_camera());
}

TEST_F(LensCalibrationTest, FramesWithoutAChessboardAreRefusedNamingThem) {
    std::vector<std::pair<std::string, cv::Mat>> frames(frames_->begin(), frames_->begin() + 3);
    frames.emplace_back("blank_a", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
    frames.emplace_back("blank_b", cv::Mat(480, 640, CV_8UC1, cv::Scalar(40)));
    try {
        calibrate_lens(frames, Chessboard{{9, 6}, 30});
        FAIL() << "calibrated from 3 views";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(
                      "found in 3 of 5 frames; at least 5 are needed (not found: blank_a, blank_b)"),
                  std::string::npos)
            << e.what();
    }
    frames.emplace_back("small", cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)));
    EXPECT_THROW(calibrate_lens(frames, Chessboard{{9, 6}, 30}), std::runtime_error);
}

}  // namespace
}  // namespace facecap::tools
