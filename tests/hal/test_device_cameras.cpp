// Device camera backends without a device: format negotiation, Y10P unpacking, MJPEG decode of a real
// JPEG, and clear errors (no crash, no hang) when the device is absent or is not a camera.
#include <linux/videodev2.h>

#include <fstream>

#include <gtest/gtest.h>

#include "facecap/hal/camera.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/hal/pixel_convert.hpp"
#include "facecap/hal/v4l2_formats.hpp"
#include "hal_test_util.hpp"
#include "test_data.hpp"

using namespace facecap::hal;

namespace {
std::string open_error(const std::string& backend, const std::string& device) {
    CameraOptions o;
    o.device = device;
    try {
        auto cam = create_camera(backend, o);
    } catch (const CameraError& e) {
        return e.what();
    }
    return "opened";
}
}  // namespace

TEST(Formats, NamesRoundTrip) {
    for (auto f : {PixelFormat::automatic, PixelFormat::grey, PixelFormat::y10, PixelFormat::y10p,
                   PixelFormat::yuyv, PixelFormat::nv12, PixelFormat::yuv420, PixelFormat::mjpeg})
        EXPECT_EQ(parse_pixel_format(pixel_format_name(f)), f);
    EXPECT_FALSE(parse_pixel_format("rgb24"));
}

TEST(Formats, Negotiation) {
    using P = PixelFormat;
    EXPECT_EQ(choose_pixel_format({P::mjpeg, P::yuyv}, P::automatic, "cam"), P::yuyv);
    EXPECT_EQ(choose_pixel_format({P::mjpeg, P::yuyv, P::nv12}, P::automatic, "cam"), P::nv12);
    EXPECT_EQ(choose_pixel_format({P::y10p, P::y10, P::grey}, P::automatic, "cam"), P::grey);
    EXPECT_EQ(choose_pixel_format({P::y10, P::y10p}, P::automatic, "cam"), P::y10p);
    EXPECT_EQ(choose_pixel_format({P::mjpeg}, P::automatic, "cam"), P::mjpeg);
    EXPECT_EQ(choose_pixel_format({P::mjpeg, P::yuyv}, P::mjpeg, "cam"), P::mjpeg);
    try {
        choose_pixel_format({P::mjpeg, P::yuyv}, P::grey, "v4l2 camera /dev/video3");
        FAIL();
    } catch (const CameraError& e) {
        EXPECT_STREQ(
            e.what(),
            "v4l2 camera /dev/video3: pixel format 'grey' is not available; the camera offers mjpeg, yuyv");
    }
    EXPECT_THROW(choose_pixel_format({}, P::automatic, "cam"), CameraError);
}

TEST(Formats, V4l2Fourccs) {
    EXPECT_EQ(fourcc_to_string(V4L2_PIX_FMT_Y10P), "Y10P");
    EXPECT_EQ(fourcc_to_string(V4L2_PIX_FMT_MJPEG), "MJPG");
    EXPECT_EQ(pixel_format_from_v4l2(V4L2_PIX_FMT_GREY), PixelFormat::grey);
    EXPECT_EQ(pixel_format_from_v4l2(V4L2_PIX_FMT_JPEG), PixelFormat::mjpeg);
    EXPECT_EQ(pixel_format_from_v4l2(V4L2_PIX_FMT_YUV420), PixelFormat::yuv420);
    EXPECT_FALSE(pixel_format_from_v4l2(V4L2_PIX_FMT_RGB24));
    for (auto f : {PixelFormat::grey, PixelFormat::y10, PixelFormat::y10p, PixelFormat::yuyv,
                   PixelFormat::nv12, PixelFormat::yuv420, PixelFormat::mjpeg})
        EXPECT_EQ(pixel_format_from_v4l2(v4l2_fourcc_for(f)), f);
}

TEST(Y10p, UnpackMatchesAReferencePacker) {
    // Pack known 10-bit values the MIPI way, independently of the unpacker, then unpack them.
    const int width = 11;  // two full groups and a partial one
    std::vector<std::uint16_t> values(width);
    for (int i = 0; i < width; ++i) values[i] = static_cast<std::uint16_t>((i * 97 + 3) % 1024);
    values[0] = 1023;
    values[1] = 0;
    values[2] = 1;
    values[3] = 514;
    std::vector<std::uint8_t> packed;
    for (int g = 0; g < width; g += 4) {
        const int n = std::min(4, width - g);
        std::uint8_t low = 0;
        for (int k = 0; k < n; ++k) {
            packed.push_back(static_cast<std::uint8_t>(values[g + k] >> 2));
            low = static_cast<std::uint8_t>(low | ((values[g + k] & 3) << (2 * k)));
        }
        packed.push_back(low);
    }
    ASSERT_EQ(packed.size(), y10p_row_bytes(width));
    EXPECT_EQ(y10p_row_bytes(8), 10u);
    EXPECT_EQ(y10p_row_bytes(9), 12u);
    std::vector<std::uint16_t> unpacked(width);
    unpack_y10p_row(packed.data(), width, unpacked.data());
    EXPECT_EQ(unpacked, values);
    std::vector<std::uint8_t> luma(width);
    y10p_row_to_luma8(packed.data(), width, luma.data());
    for (int i = 0; i < width; ++i) EXPECT_EQ(luma[i], values[i] >> 2) << i;
}

TEST(RawToLuma, LayoutsWithStride) {
    JpegDecoder jpeg;
    cv::Mat out;
    bool view = false;
    std::string err;
    // GREY with 8 bytes of padding per row: a view, no copy.
    std::vector<std::uint8_t> grey(3 * 12, 0);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x) grey[y * 12 + x] = static_cast<std::uint8_t>(10 * y + x);
    ASSERT_TRUE(
        raw_to_luma({PixelFormat::grey, grey.data(), grey.size(), 4, 3, 12}, jpeg, "g", out, view, err))
        << err;
    EXPECT_TRUE(view);
    EXPECT_EQ(out.data, grey.data());
    EXPECT_EQ(out.step[0], 12u);
    EXPECT_EQ(out.at<std::uint8_t>(2, 3), 23);
    // YUYV: every other byte.
    std::vector<std::uint8_t> yuyv = {1, 128, 2, 128, 3, 128, 4, 128};
    ASSERT_TRUE(
        raw_to_luma({PixelFormat::yuyv, yuyv.data(), yuyv.size(), 4, 1, 8}, jpeg, "y", out, view, err));
    EXPECT_FALSE(view);
    EXPECT_EQ(out.at<std::uint8_t>(0, 3), 4);
    // Y10 little-endian.
    std::vector<std::uint8_t> y10 = {0xFF, 0x03, 0x00, 0x02};
    ASSERT_TRUE(raw_to_luma({PixelFormat::y10, y10.data(), y10.size(), 2, 1, 4}, jpeg, "t", out, view, err));
    EXPECT_EQ(out.at<std::uint8_t>(0, 0), 255);
    EXPECT_EQ(out.at<std::uint8_t>(0, 1), 128);
    // A short buffer is refused with sizes in the message.
    EXPECT_FALSE(
        raw_to_luma({PixelFormat::grey, grey.data(), 20, 4, 3, 12}, jpeg, "/dev/video0", out, view, err));
    EXPECT_NE(err.find("buffer has 20 bytes"), std::string::npos) << err;
    EXPECT_FALSE(
        raw_to_luma({PixelFormat::yuyv, yuyv.data(), yuyv.size(), 4, 1, 4}, jpeg, "s", out, view, err));
    EXPECT_NE(err.find("stride 4"), std::string::npos) << err;
}

TEST(RawToLuma, MjpegOfARealJpeg) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00003.jpg");
    const auto file = facecap::test::data_dir() / "talking_face/images/franck_00003.jpg";
    const std::string bytes = facecap::test::read_file(file);
    JpegDecoder jpeg;
    cv::Mat out;
    bool view = true;
    std::string err;
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    ASSERT_TRUE(
        raw_to_luma({PixelFormat::mjpeg, data, bytes.size(), 720, 576, 0}, jpeg, "uvc", out, view, err))
        << err;
    EXPECT_FALSE(view);
    EXPECT_EQ(cv::norm(out, read_luma(file), cv::NORM_INF), 0.0);
    // A frame cut short by USB is an error for that frame, not a crash.
    EXPECT_FALSE(
        raw_to_luma({PixelFormat::mjpeg, data, bytes.size() / 3, 720, 576, 0}, jpeg, "uvc", out, view, err));
    EXPECT_NE(err.find("uvc: corrupt"), std::string::npos) << err;
    // A stream that announced another size.
    EXPECT_FALSE(
        raw_to_luma({PixelFormat::mjpeg, data, bytes.size(), 640, 480, 0}, jpeg, "uvc", out, view, err));
    EXPECT_NE(err.find("720x576, stream is 640x480"), std::string::npos) << err;
}

TEST(V4l2Camera, NoDeviceGivesAClearError) {
    EXPECT_EQ(open_error("v4l2", "/dev/video-none-such"),
              "v4l2 camera /dev/video-none-such: cannot open: No such file or directory");
    // /dev/null opens but is no V4L2 device.
    EXPECT_NE(open_error("v4l2", "/dev/null").find("not a V4L2 device"), std::string::npos);
    const auto dir = facecap::test::fresh_temp_dir();
    std::ofstream(dir / "plain") << "x";
    EXPECT_NE(open_error("v4l2", (dir / "plain").string()).find("not a V4L2 device"), std::string::npos);
}

TEST(V4l2Camera, RealDeviceIfPresent) {
    if (!std::filesystem::exists("/dev/video0")) GTEST_SKIP() << "no /dev/video0";
    CameraOptions o;
    o.device = "/dev/video0";
    std::unique_ptr<Camera> cam;
    try {
        cam = create_camera("v4l2", o);
    } catch (const CameraError& e) {
        GTEST_SKIP() << e.what();
    }
    cam->configure({});
    cam->start();
    Frame f;
    const auto st = cam->next(f, 3'000'000'000LL);
    ASSERT_EQ(st, CaptureStatus::ok) << cam->last_error();
    EXPECT_EQ(f.luma.type(), CV_8UC1);
    EXPECT_GT(f.monotonic_ns, 0);
}

TEST(LibcameraCamera, NoCameraGivesAClearError) {
    const std::string e = open_error("libcamera", "");
    if (e == "opened") GTEST_SKIP() << "a libcamera camera is present";
    EXPECT_NE(e.find("libcamera"), std::string::npos) << e;
    EXPECT_NE(e.find("no camera found"), std::string::npos) << e;
    // A second attempt reuses the camera manager and fails the same way.
    EXPECT_EQ(open_error("libcamera", "imx296@1a"), e);
}
