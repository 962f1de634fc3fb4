// The libcamera backend against libcamera's own `virtual` pipeline handler (libcamera >= 0.4, the trixie
// stage): Talking Face JPEGs played as NV12 frames through memfd buffers (no dma-heap here), in order, one
// kept in four (the handler shows each image 4 times), the stream ending after camera.max_frames; three
// start/stop cycles; requests paced at a given rate; a disconnection is a clear status; list_cameras names the
// camera and its modes.
#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/image_io.hpp"
#include <libcamera/camera.h>

#include "facecap/hal/internal/libcamera_backend.hpp"
#include "hal_test_util.hpp"
#include "test_data.hpp"
#include "virtual_camera.hpp"

using namespace facecap::hal;
namespace fs = std::filesystem;

namespace {

constexpr int kImages = 12;

// The first kImages Talking Face JPEGs as the handler's frames (test::VirtualCameraConfig holds the file).
class VirtualCamera : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
        dir_ = facecap::test::fresh_temp_dir();
        auto images = list_image_files(facecap::test::data_dir() / "talking_face/images");
        ASSERT_GE(images.size(), static_cast<std::size_t>(kImages));
        images.resize(kImages);
        facecap::test::number_frames(images, dir_ / "frames");
        for (const auto& image : images) expected_.push_back(read_luma(image));
        config_ = std::make_unique<facecap::test::VirtualCameraConfig>(dir_ / "frames");
    }
    void TearDown() override {
        config_.reset();
        fs::remove_all(dir_);
    }
    static CameraConfig nv12() {
        CameraConfig c;
        c.width = 720;
        c.height = 576;
        c.fps = 25;
        c.pixel_format = PixelFormat::nv12;
        return c;
    }
    static CameraOptions options(std::uint64_t max_frames) {
        CameraOptions o;
        o.device = "Virtual0";
        o.frame_step = 4;
        o.max_frames = max_frames;
        return o;
    }
    // Mean absolute difference of two luma images (the handler decodes with libyuv, we with libjpeg-turbo).
    static double mad(const cv::Mat& a, const cv::Mat& b) {
        cv::Mat d;
        cv::absdiff(a, b, d);
        return cv::mean(d)[0];
    }

    fs::path dir_;
    std::vector<cv::Mat> expected_;
    std::unique_ptr<facecap::test::VirtualCameraConfig> config_;
};

}  // namespace

TEST_F(VirtualCamera, PlaysTheFramesInOrderAndEnds) {
    auto camera = create_camera("libcamera", options(kImages));
    EXPECT_EQ(camera->describe(), "libcamera Virtual0");
    const CameraConfig c = camera->configure(nv12());
    EXPECT_EQ(c.width, 720);
    EXPECT_EQ(c.height, 576);
    camera->start();
    for (int i = 0; i < kImages; ++i) {
        Frame f;
        ASSERT_EQ(camera->next(f, 5'000'000'000LL), CaptureStatus::ok) << i << ": " << camera->last_error();
        EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i));
        EXPECT_EQ(f.dropped_before, 0u);
        ASSERT_EQ(f.luma.size(), cv::Size(720, 576));
        const double same = mad(f.luma, expected_[static_cast<std::size_t>(i)]);
        EXPECT_LT(same, 2.0) << "frame " << i;
        // The right image, not its neighbour (the actor moves between frames).
        const std::size_t other = static_cast<std::size_t>(i == 0 ? 1 : i - 1);
        EXPECT_LT(same, mad(f.luma, expected_[other])) << "frame " << i;
        EXPECT_GT(f.monotonic_ns, 0);
    }
    Frame f;
    EXPECT_EQ(camera->next(f, 1'000'000'000LL), CaptureStatus::end_of_stream);
    EXPECT_EQ(camera->stats().delivered, static_cast<std::uint64_t>(kImages));
    EXPECT_EQ(camera->stats().dropped, 0u);
    camera->stop();
}

// The virtual camera completes a request as soon as it is queued; paced, the backend queues them at the rate
// asked for (here 4 x 25 per second: 25 kept frames per second). start() queues every buffer's request at
// once, then one goes per interval, so frame i (request 4 i) cannot come before (4 i - buffers) intervals after
// the first is queued: on the wall clock, and in capture timestamps less one interval (frame 0 is stamped when
// the handler gets to it). Only the lower bound is a property: a loaded machine is slower.
TEST_F(VirtualCamera, PacedRequestsGiveTheRateAskedFor) {
    CameraOptions o = options(kImages);
    o.request_rate_hz = 25.0 * o.frame_step;
    auto camera = create_camera("libcamera", o);
    const int buffers = camera->configure(nv12()).buffer_count;
    const auto t0 = std::chrono::steady_clock::now();
    camera->start();
    std::vector<std::int64_t> stamps;
    for (int i = 0; i < kImages; ++i) {
        Frame f;
        ASSERT_EQ(camera->next(f, 5'000'000'000LL), CaptureStatus::ok) << i << ": " << camera->last_error();
        EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i));
        EXPECT_LT(mad(f.luma, expected_[static_cast<std::size_t>(i)]), 2.0) << "frame " << i;
        stamps.push_back(f.monotonic_ns);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double span = static_cast<double>(stamps.back() - stamps.front()) / 1e9;
    const double least = (4.0 * (kImages - 1) - buffers) / o.request_rate_hz;
    EXPECT_GE(span, least - 1.0 / o.request_rate_hz) << "timestamps span " << span << " s";
    EXPECT_GE(wall, least) << "delivered in " << wall << " s";
    EXPECT_EQ(camera->stats().dropped, 0u);
    std::printf("paced at 25 fps: %d frames, timestamps span %.3f s, %.3f s on the wall clock\n", kImages, span,
                wall);
    camera->stop();
}

TEST_F(VirtualCamera, StartsAndStopsAcrossThreeTakes) {
    auto camera = create_camera("libcamera", options(5));
    camera->configure(nv12());
    for (int take = 0; take < 3; ++take) {
        camera->start();
        for (int i = 0; i < 5; ++i) {
            Frame f;
            ASSERT_EQ(camera->next(f, 5'000'000'000LL), CaptureStatus::ok) << take << "/" << i;
            EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i)) << "numbered from 0 in each take";
        }
        Frame f;
        EXPECT_EQ(camera->next(f, 1'000'000'000LL), CaptureStatus::end_of_stream);
        camera->stop();
        EXPECT_EQ(camera->next(f, 0), CaptureStatus::not_started);
    }
    EXPECT_EQ(camera->stats().delivered, 15u);
}

TEST_F(VirtualCamera, ADisconnectedCameraIsAClearStatusAndHeldFramesStayValid) {
    auto camera = create_camera("libcamera", options(0));
    camera->configure(nv12());
    camera->start();
    Frame held;
    ASSERT_EQ(camera->next(held, 5'000'000'000LL), CaptureStatus::ok);
    const cv::Mat copy = held.luma.clone();
    // What libcamera does when the device goes away: the camera's disconnected signal.
    auto manager = facecap::hal::internal::libcamera_manager();
    manager->get("Virtual0")->disconnected.emit();
    Frame f;
    EXPECT_EQ(camera->next(f, 1'000'000'000LL), CaptureStatus::disconnected);
    EXPECT_EQ(camera->last_error(), "libcamera camera Virtual0 disconnected (unplugged, or its pipeline went away)");
    EXPECT_EQ(cv::norm(held.luma, copy, cv::NORM_INF), 0.0);
    held.release();
    camera->stop();
}

TEST_F(VirtualCamera, ControlsTheVirtualCameraLacksAreNamed) {
    auto camera = create_camera("libcamera", options(0));
    CameraConfig c = nv12();
    c.controls.auto_exposure = false;
    c.controls.exposure_us = 10000;
    camera->configure(c);
    try {
        camera->start();
        FAIL() << "started with a control the camera does not have";
    } catch (const CameraError& e) {
        EXPECT_NE(std::string(e.what()).find("camera.auto_exposure: the camera has no AeEnable control"),
                  std::string::npos)
            << e.what();
    }
    // Sizes it does not offer are refused naming what it offers.
    CameraConfig big = nv12();
    big.width = 1920;
    big.height = 1080;
    try {
        camera->configure(big);
        FAIL();
    } catch (const CameraError& e) {
        EXPECT_NE(std::string(e.what()).find("1920x1080 is not available; the camera offers 720x576"),
                  std::string::npos)
            << e.what();
    }
}

TEST_F(VirtualCamera, ListCamerasNamesIdModelAndModes) {
    const auto cameras = list_cameras("libcamera");
    ASSERT_EQ(cameras.size(), 1u);
    EXPECT_EQ(cameras[0].id, "Virtual0");
    EXPECT_EQ(cameras[0].model, "facecap test face");
    bool nv12_mode = false;
    for (const auto& m : cameras[0].modes) nv12_mode |= m.rfind("stream NV12:", 0) == 0;
    EXPECT_TRUE(nv12_mode) << (cameras[0].modes.empty() ? "no modes" : cameras[0].modes[0]);
}
