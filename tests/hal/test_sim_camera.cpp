// The sim camera: Talking Face frames with exact virtual-time timestamps, drops, looping, Y4M and
// synthetic sources, and clear errors.
#include <fstream>

#include <gtest/gtest.h>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/image_io.hpp"
#include "hal_test_util.hpp"
#include "test_data.hpp"

using namespace facecap::hal;
namespace fs = std::filesystem;

namespace {

fs::path images() {
    return facecap::test::data_dir() / "talking_face/images";
}

std::unique_ptr<Camera> open_sim(Clock& clock, const std::string& path, bool loop = false,
                                 SimPacing pacing = SimPacing::clock) {
    CameraOptions o;
    o.device = path;
    o.clock = &clock;
    o.loop = loop;
    o.pacing = pacing;
    return create_camera("sim", o);
}

// Draws a bright square whose position encodes the frame index; ends after `count` frames.
class MovingSquare final : public FrameGenerator {
  public:
    explicit MovingSquare(std::uint64_t count) : count_(count) {}
    void configure(cv::Size size) override {
        size_ = size;
        ++configured;
    }
    bool generate(std::uint64_t index, cv::Mat& luma) override {
        if (index >= count_) return false;
        luma.setTo(0);
        luma(cv::Rect(static_cast<int>(index % 10) * 4, 2, 4, 4)).setTo(255);
        return true;
    }
    cv::Size size_;
    int configured = 0;

  private:
    std::uint64_t count_;
};

}  // namespace

class SimCameraRate : public ::testing::TestWithParam<double> {};

TEST_P(SimCameraRate, TalkingFaceFramesWithExactTimestamps) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const double fps = GetParam();
    VirtualClock clock(5'000'000'000LL, 1'700'000'000'000'000'000LL, true);
    auto cam = open_sim(clock, images().string());
    CameraConfig want;
    want.fps = fps;
    const CameraConfig got = cam->configure(want);
    EXPECT_EQ(got.width, 720);
    EXPECT_EQ(got.height, 576);
    cam->start();
    const auto files = list_image_files(images());
    ASSERT_GE(files.size(), 30u);
    Frame f;
    for (std::uint64_t n = 0; n < 30; ++n) {
        ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok) << cam->last_error();
        const auto expect_t = 5'000'000'000LL + static_cast<Nanos>(std::llround(n * 1e9 / fps));
        EXPECT_EQ(f.monotonic_ns, expect_t) << n;
        EXPECT_EQ(f.realtime_ns, expect_t + 1'700'000'000'000'000'000LL);
        EXPECT_EQ(clock.monotonic_ns(), expect_t);  // delivered exactly at its time
        EXPECT_EQ(f.sequence, n);
        EXPECT_EQ(f.dropped_before, 0u);
        EXPECT_EQ(f.source, files[n].stem().string());
        ASSERT_EQ(f.luma.type(), CV_8UC1);
        if (n == 7) {
            EXPECT_EQ(cv::norm(f.luma, read_luma(files[7]), cv::NORM_INF), 0.0);
        }
    }
    EXPECT_EQ(cam->stats().delivered, 30u);
}

INSTANTIATE_TEST_SUITE_P(Rates, SimCameraRate, ::testing::Values(25.0, 60.0, 120.0));

TEST(SimCamera, EndOfStreamAndLoop) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    for (int i = 0; i < 3; ++i)
        write_pgm(dir / ("f_" + std::to_string(i) + ".pgm"), cv::Mat(4, 6, CV_8UC1, cv::Scalar(i * 10)));
    {
        VirtualClock clock;
        auto cam = open_sim(clock, dir.string());
        CameraConfig c;
        c.fps = 25;
        cam->configure(c);
        cam->start();
        Frame f;
        for (int i = 0; i < 3; ++i) {
            ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
            EXPECT_EQ(f.luma.at<std::uint8_t>(0, 0), i * 10);
            EXPECT_EQ(f.source, "f_" + std::to_string(i));
        }
        EXPECT_EQ(cam->next(f, -1), CaptureStatus::end_of_stream);
        EXPECT_EQ(cam->next(f, -1), CaptureStatus::end_of_stream);
    }
    {
        VirtualClock clock;
        auto cam = open_sim(clock, dir.string(), true);
        CameraConfig c;
        c.fps = 10;
        cam->configure(c);
        cam->start();
        Frame f;
        for (int i = 0; i < 7; ++i) {
            ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
            EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i));
            EXPECT_EQ(f.source, "f_" + std::to_string(i % 3));
            EXPECT_EQ(f.monotonic_ns, i * 100'000'000LL);
        }
    }
}

TEST(SimCamera, SlowConsumerSeesDrops) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    for (int i = 0; i < 20; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "g_%02d.pgm", i);
        write_pgm(dir / name, cv::Mat(2, 2, CV_8UC1, cv::Scalar(i)));
    }
    VirtualClock clock(0, 0, true);
    auto cam = open_sim(clock, dir.string());
    CameraConfig c;
    c.fps = 25;  // 40 ms per frame
    c.buffer_count = 2;
    cam->configure(c);
    cam->start();
    Frame f;
    ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
    EXPECT_EQ(f.sequence, 0u);
    // The consumer works for 200 ms: frames 1..5 have been captured; with 2 buffers, 4 and 5 are kept.
    clock.advance(200'000'000);
    ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
    EXPECT_EQ(f.sequence, 4u);
    EXPECT_EQ(f.dropped_before, 3u);
    EXPECT_EQ(f.monotonic_ns, 160'000'000);
    EXPECT_EQ(f.luma.at<std::uint8_t>(0, 0), 4);
    EXPECT_EQ(f.source, "g_04");
    ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
    EXPECT_EQ(f.sequence, 5u);
    EXPECT_EQ(f.dropped_before, 0u);
    EXPECT_EQ(cam->stats().dropped, 3u);
    // As fast as consumed: never drops, timestamps still at the nominal rate.
    VirtualClock clock2(0, 0, true);
    auto fast = open_sim(clock2, dir.string(), false, SimPacing::asfast);
    fast->configure(c);
    fast->start();
    ASSERT_EQ(fast->next(f, -1), CaptureStatus::ok);
    clock2.advance(1'000'000'000);
    ASSERT_EQ(fast->next(f, -1), CaptureStatus::ok);
    EXPECT_EQ(f.sequence, 1u);
    EXPECT_EQ(f.dropped_before, 0u);
    EXPECT_EQ(f.monotonic_ns, 40'000'000);
}

TEST(SimCamera, TimeoutOnAManualClock) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    write_pgm(dir / "a.pgm", cv::Mat(2, 2, CV_8UC1, cv::Scalar(1)));
    write_pgm(dir / "b.pgm", cv::Mat(2, 2, CV_8UC1, cv::Scalar(2)));
    VirtualClock clock(0, 0, true);
    auto cam = open_sim(clock, dir.string());
    CameraConfig c;
    c.fps = 10;
    cam->configure(c);
    cam->start();
    Frame f;
    ASSERT_EQ(cam->next(f, 0), CaptureStatus::ok);
    EXPECT_EQ(cam->next(f, 50'000'000), CaptureStatus::timeout);  // next frame is due at 100 ms
    EXPECT_EQ(clock.monotonic_ns(), 50'000'000);
    ASSERT_EQ(cam->next(f, 50'000'000), CaptureStatus::ok);
    EXPECT_EQ(f.monotonic_ns, 100'000'000);
}

TEST(SimCamera, Y4mSource) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00004.jpg");
    const fs::path dir = facecap::test::fresh_temp_dir();
    const auto files = list_image_files(images());
    {
        Y4mWriter w(dir / "talk.y4m", 720, 576, 30, 1, Y4mWriter::Chroma::yuv420);
        for (int i = 0; i < 5; ++i) w.write(read_luma(files[i]));
        w.close();
    }
    VirtualClock clock;
    auto cam = open_sim(clock, (dir / "talk.y4m").string(), true);
    const CameraConfig got = cam->configure({});  // rate from the Y4M header
    EXPECT_DOUBLE_EQ(got.fps, 30.0);
    cam->start();
    Frame f;
    for (int i = 0; i < 12; ++i) {
        ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok) << cam->last_error();
        EXPECT_EQ(cv::norm(f.luma, read_luma(files[i % 5]), cv::NORM_INF), 0.0) << i;
        char stem[32];
        std::snprintf(stem, sizeof stem, "talk_%05d", i % 5);
        EXPECT_EQ(f.source, stem);
        EXPECT_EQ(f.monotonic_ns, std::llround(i * 1e9 / 30));
    }
}

TEST(SimCamera, SyntheticGenerator) {
    VirtualClock clock;
    auto gen = std::make_shared<MovingSquare>(12);
    CameraOptions o;
    o.clock = &clock;
    o.generator = gen;
    auto cam = create_camera("sim", o);
    EXPECT_THROW(cam->configure({}), CameraError);  // a synthetic source needs a size
    CameraConfig c;
    c.width = 64;
    c.height = 8;
    c.fps = 60;
    cam->configure(c);
    EXPECT_EQ(gen->size_, cv::Size(64, 8));
    cam->start();
    Frame f;
    std::uint64_t n = 0;
    CaptureStatus st;
    while ((st = cam->next(f, -1)) == CaptureStatus::ok) {
        const int x = static_cast<int>(n % 10) * 4;
        EXPECT_EQ(f.luma.at<std::uint8_t>(3, x + 1), 255) << n;
        EXPECT_EQ(f.luma.at<std::uint8_t>(3, (x + 20) % 40 + 1), 0) << n;
        EXPECT_EQ(f.sequence, n);
        EXPECT_EQ(f.monotonic_ns, std::llround(n * 1e9 / 60));
        ++n;
    }
    EXPECT_EQ(st, CaptureStatus::end_of_stream);
    EXPECT_EQ(n, 12u);
}

TEST(SimCamera, HeldFramesAreNotOverwritten) {
    VirtualClock clock;
    auto gen = std::make_shared<MovingSquare>(5);
    CameraOptions o;
    o.clock = &clock;
    o.generator = gen;
    auto cam = create_camera("sim", o);
    CameraConfig c;
    c.width = 40;
    c.height = 8;
    c.fps = 25;
    cam->configure(c);
    cam->start();
    Frame a, b;
    ASSERT_EQ(cam->next(a, -1), CaptureStatus::ok);
    ASSERT_EQ(cam->next(b, -1), CaptureStatus::ok);
    EXPECT_EQ(a.luma.at<std::uint8_t>(3, 1), 255);  // frame 0's square is still where it was
    EXPECT_EQ(b.luma.at<std::uint8_t>(3, 5), 255);
    EXPECT_NE(a.luma.data, b.luma.data);
}

TEST(SimCamera, Errors) {
    VirtualClock clock;
    const fs::path dir = facecap::test::fresh_temp_dir();
    auto message = [&](auto fn) -> std::string {
        try {
            fn();
        } catch (const CameraError& e) {
            return e.what();
        }
        return "no error";
    };
    EXPECT_NE(message([&] { open_sim(clock, (dir / "absent").string()); }).find("absent: no such file"),
              std::string::npos);
    EXPECT_NE(message([&] { open_sim(clock, dir.string()); }).find("no .jpg/.jpeg/.pgm/.ppm frames"),
              std::string::npos);
    EXPECT_NE(message([&] { open_sim(clock, ""); }).find("camera.sim.path"), std::string::npos);
    EXPECT_NE(message([&] {
                  create_camera("webcam", {});
              }).find("unknown camera backend 'webcam' (known: libcamera, sim, v4l2)"),
              std::string::npos);
    write_pgm(dir / "a.pgm", cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)));
    {
        std::ofstream bad(dir / "b.pgm", std::ios::binary);
        bad << "P5\n4 4\n255\nxx";
    }
    write_pgm(dir / "c.pgm", cv::Mat(6, 4, CV_8UC1, cv::Scalar(3)));
    auto cam = open_sim(clock, dir.string());
    CameraConfig c;
    EXPECT_NE(message([&] { cam->configure(c); }).find("camera.fps"), std::string::npos);
    c.fps = 25;
    c.width = 8;
    c.height = 8;
    EXPECT_NE(message([&] { cam->configure(c); }).find("frames are 4x4, configured 8x8"), std::string::npos);
    c.width = c.height = 0;
    c.pixel_format = PixelFormat::yuyv;
    EXPECT_NE(message([&] { cam->configure(c); }).find("grey frames only"), std::string::npos);
    c.pixel_format = PixelFormat::automatic;
    cam->configure(c);
    Frame f;
    EXPECT_EQ(cam->next(f, -1), CaptureStatus::not_started);
    cam->start();
    EXPECT_EQ(cam->next(f, -1), CaptureStatus::ok);
    EXPECT_EQ(cam->next(f, -1), CaptureStatus::error);
    EXPECT_NE(cam->last_error().find("b.pgm: truncated PGM"), std::string::npos) << cam->last_error();
    EXPECT_EQ(cam->next(f, -1), CaptureStatus::error);
    EXPECT_NE(cam->last_error().find("c.pgm: frame is 4x6, stream is 4x4"), std::string::npos)
        << cam->last_error();
    EXPECT_EQ(cam->next(f, -1), CaptureStatus::end_of_stream);
}

// Issue 22 defect 5: an unreadable frame keeps its slot (sequence, timestamps, source, and the virtual clock
// moves on) and says so (Frame::unreadable), so the daemon can record it as lost.
TEST(SimCamera, UnreadableFramesKeepTheirSlot) {
    VirtualClock clock;
    const fs::path dir = facecap::test::fresh_temp_dir();
    write_pgm(dir / "a.pgm", cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)));
    std::ofstream(dir / "b.pgm", std::ios::binary) << "P5\n4 4\n255\nxx";
    write_pgm(dir / "c.pgm", cv::Mat(4, 4, CV_8UC1, cv::Scalar(3)));
    auto cam = open_sim(clock, dir.string());
    CameraConfig c;
    c.fps = 25;
    cam->configure(c);
    cam->start();
    Frame f;
    ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
    EXPECT_FALSE(f.unreadable);
    ASSERT_EQ(cam->next(f, -1), CaptureStatus::error);
    EXPECT_TRUE(f.unreadable);
    EXPECT_EQ(f.sequence, 1u);
    EXPECT_EQ(f.source, "b");
    EXPECT_EQ(f.monotonic_ns, 40'000'000);
    EXPECT_TRUE(f.luma.empty());
    EXPECT_EQ(clock.monotonic_ns(), 40'000'000) << "the virtual clock stood still on an unreadable frame";
    ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok);
    EXPECT_FALSE(f.unreadable);
    EXPECT_EQ(f.sequence, 2u);
    EXPECT_EQ(f.dropped_before, 0u);
    EXPECT_EQ(f.luma.at<std::uint8_t>(0, 0), 3);
    EXPECT_EQ(cam->stats().errors, 1u);
    EXPECT_EQ(cam->next(f, -1), CaptureStatus::end_of_stream);
}

namespace {

fs::path write_y4m(const fs::path& file, const std::string& body) {
    std::ofstream out(file, std::ios::binary);
    out << "YUV4MPEG2 W4 H2 F25:1 Ip A1:1 Cmono\n" << body;
    return file;
}

std::string open_error(Clock& clock, const fs::path& file, bool loop) {
    try {
        open_sim(clock, file.string(), loop);
    } catch (const CameraError& e) {
        return e.what();
    }
    return "no error";
}

}  // namespace

// Issue 22 defect 5: a Y4M without a (readable) FRAME marker is refused at open, naming the file: it played
// nothing and the daemon's sim script waited for its first frame for ever.
TEST(SimCamera, Y4mWithoutAFrameIsRefusedNamingTheFile) {
    VirtualClock clock;
    const fs::path dir = facecap::test::fresh_temp_dir();
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"", "no FRAME marker"},
        {std::string(64, '\x80'), "no complete frame: frame 0 is cut (FRAME line has no newline)"},
        {"abc\ndef\nFRAME\n12345678", "bad Y4M frame marker after frame 0 (expected FRAME, got 'abc')"},
        {"FRAMEX\n12345678", "bad Y4M frame marker after frame 0"},
        {std::string(100000, 'q'), "FRAME line too long"},
        {"FRAME\n1234", "no complete frame: frame 0 is cut (4 of 8 bytes)"},
    };
    for (const bool loop : {false, true}) {
        for (const auto& [body, why] : cases) {
            SCOPED_TRACE(std::string(loop ? "loop, " : "") + std::to_string(body.size()) + " bytes");
            const fs::path y4m = write_y4m(dir / "noframe.y4m", body);
            const std::string e = open_error(clock, y4m, loop);
            EXPECT_NE(e.find(y4m.string() + ": "), std::string::npos) << e;
            EXPECT_NE(e.find(why), std::string::npos) << e;
        }
    }
}

// A bad FRAME marker after good frames: that frame is unreadable (its slot kept), and the readable stream
// ends there: a plain stream ends, a looping one replays the frames before it.
TEST(SimCamera, Y4mBadMarkerMidStreamEndsTheReadableStream) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    const fs::path y4m =
        write_y4m(dir / "bad.y4m", "FRAME\n11111111FRAME\n22222222GARBAGE\nmore\nFRAME\n33333333");
    for (const bool loop : {false, true}) {
        SCOPED_TRACE(loop ? "loop" : "no loop");
        VirtualClock clock;
        auto cam = open_sim(clock, y4m.string(), loop);
        cam->configure({});
        cam->start();
        Frame f;
        for (int i = 0; i < 2; ++i) {
            ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok) << cam->last_error();
            EXPECT_EQ(f.luma.at<std::uint8_t>(0, 0), '1' + i);
        }
        ASSERT_EQ(cam->next(f, -1), CaptureStatus::error);
        EXPECT_TRUE(f.unreadable);
        EXPECT_EQ(f.sequence, 2u);
        EXPECT_EQ(f.source, "bad_00002");
        EXPECT_EQ(f.monotonic_ns, 80'000'000);
        EXPECT_NE(cam->last_error().find(y4m.string() + ": bad Y4M frame marker after frame 2"),
                  std::string::npos)
            << cam->last_error();
        if (!loop) {
            EXPECT_EQ(cam->next(f, -1), CaptureStatus::end_of_stream);
            continue;
        }
        for (std::uint64_t n = 3; n < 9; ++n) {
            ASSERT_EQ(cam->next(f, -1), CaptureStatus::ok) << cam->last_error();
            EXPECT_EQ(f.sequence, n);
            EXPECT_EQ(f.luma.at<std::uint8_t>(0, 0), '1' + static_cast<int>(n % 2));
        }
        EXPECT_EQ(cam->stats().errors, 1u);
    }
}
