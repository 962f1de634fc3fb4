// Image files: JPEG luma of real Talking Face frames, PGM/PPM, Y4M, and clear errors on bad files.
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>
#include <turbojpeg.h>

#include "facecap/hal/image_io.hpp"
#include "hal_test_util.hpp"
#include "test_data.hpp"

using namespace facecap::hal;
namespace fs = std::filesystem;

namespace {

void write_bytes(const fs::path& p, const std::string& bytes) {
    std::ofstream f(p, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Asserts that `fn` throws ImageError whose message names `file` and contains `needle`.
template <typename Fn>
void expect_image_error(Fn fn, const fs::path& file, const std::string& needle) {
    try {
        fn();
        ADD_FAILURE() << "no ImageError for " << file;
    } catch (const ImageError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(file.string()), std::string::npos) << what;
        EXPECT_NE(what.find(needle), std::string::npos) << "wanted '" << needle << "' in: " << what;
        EXPECT_EQ(e.file(), file.string());
    }
}

fs::path franck(int n) {
    char name[64];
    std::snprintf(name, sizeof name, "talking_face/images/franck_%05d.jpg", n);
    return facecap::test::data_dir() / name;
}

}  // namespace

TEST(ReadLuma, TalkingFaceJpegIsTheYPlane) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const fs::path file = franck(0);
    const cv::Mat y = read_luma(file);
    ASSERT_EQ(y.type(), CV_8UC1);
    EXPECT_EQ(y.cols, 720);
    EXPECT_EQ(y.rows, 576);

    // Independent check: decode to RGB with libjpeg-turbo and apply BT.601 luma weights. The JPEG's Y
    // plane and the luma of its RGB decode agree up to colour-conversion rounding and chroma upsampling.
    const std::string bytes = facecap::test::read_file(file);
    tjhandle h = tjInitDecompress();
    std::vector<unsigned char> rgb(720 * 576 * 3);
    ASSERT_EQ(tjDecompress2(h, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), rgb.data(),
                            720, 0, 576, TJPF_RGB, TJFLAG_ACCURATEDCT),
              0);
    tjDestroy(h);
    double sum_abs = 0;
    int max_abs = 0;
    for (int i = 0; i < 720 * 576; ++i) {
        const double l = 0.299 * rgb[3 * i] + 0.587 * rgb[3 * i + 1] + 0.114 * rgb[3 * i + 2];
        const int d = std::abs(static_cast<int>(std::lround(l)) - y.data[i]);
        sum_abs += d;
        max_abs = std::max(max_abs, d);
    }
    EXPECT_LT(sum_abs / (720 * 576), 1.0);
    EXPECT_LE(max_abs, 12);  // clipping of out-of-gamut RGB at strong chroma edges
    // A real picture, not a flat fill.
    cv::Scalar mean, stddev;
    cv::meanStdDev(y, mean, stddev);
    EXPECT_GT(stddev[0], 20.0);
}

TEST(ReadLuma, ConsecutiveFramesDifferButAreClose) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00001.jpg");
    const cv::Mat a = read_luma(franck(0)), b = read_luma(franck(1));
    const double mad = cv::norm(a, b, cv::NORM_L1) / a.total();
    EXPECT_GT(mad, 0.0);
    EXPECT_LT(mad, 10.0);
}

TEST(ReadLuma, TruncatedJpegIsRefused) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const fs::path dir = facecap::test::fresh_temp_dir();
    const std::string bytes = facecap::test::read_file(franck(0));
    const fs::path half = dir / "half.jpg";
    write_bytes(half, bytes.substr(0, bytes.size() / 2));
    expect_image_error([&] { read_luma(half); }, half, "JPEG");
    const fs::path header_only = dir / "header_only.jpg";
    write_bytes(header_only, bytes.substr(0, 20));
    expect_image_error([&] { read_luma(header_only); }, header_only, "corrupt JPEG");
}

TEST(ReadLuma, CorruptJpegIsRefused) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const fs::path dir = facecap::test::fresh_temp_dir();
    std::string bytes = facecap::test::read_file(franck(0));
    // Destroy the frame header (SOF0 marker FF C0 and what follows).
    std::string no_sof = bytes;
    const auto sof = no_sof.find("\xFF\xC0");
    ASSERT_NE(sof, std::string::npos);
    for (std::size_t i = sof; i < sof + 12; ++i) no_sof[i] = '\x55';
    const fs::path bad = dir / "no_sof.jpg";
    write_bytes(bad, no_sof);
    expect_image_error([&] { read_luma(bad); }, bad, "JPEG");
    // Markers in the entropy-coded data (FF D0.. are restart markers the stream does not declare).
    std::string garbled = bytes;
    for (std::size_t i = bytes.size() / 3; i < bytes.size() / 3 + 400; i += 2) {
        garbled[i] = '\xFF';
        garbled[i + 1] = '\xD3';
    }
    const fs::path bad2 = dir / "garbled.jpg";
    write_bytes(bad2, garbled);
    expect_image_error([&] { read_luma(bad2); }, bad2, "JPEG");
}

TEST(ReadLuma, MissingEmptyDirectoryAndUnsupported) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    expect_image_error([&] { read_luma(dir / "nope.jpg"); }, dir / "nope.jpg", "file not found");
    expect_image_error([&] { read_luma(dir); }, dir, "directory");
    write_bytes(dir / "empty.pgm", "");
    expect_image_error([&] { read_luma(dir / "empty.pgm"); }, dir / "empty.pgm", "empty file");
    write_bytes(dir / "x.png", "\x89PNG\r\n\x1a\n....");
    expect_image_error([&] { read_luma(dir / "x.png"); }, dir / "x.png", "unsupported format: PNG");
    write_bytes(dir / "a.pgm", "P2\n2 1\n255\n0 255\n");
    expect_image_error([&] { read_luma(dir / "a.pgm"); }, dir / "a.pgm", "unsupported format: ASCII");
    write_bytes(dir / "t.txt", "hello world");
    expect_image_error([&] { read_luma(dir / "t.txt"); }, dir / "t.txt", "unsupported format");
}

TEST(Pgm, EightBitRoundTripWithStride) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    cv::Mat big(40, 50, CV_8UC1);
    cv::randu(big, 0, 256);
    const cv::Mat view = big(cv::Rect(3, 5, 31, 17));  // a view with stride
    write_pgm(dir / "v.pgm", view);
    const cv::Mat back = read_luma(dir / "v.pgm");
    ASSERT_EQ(back.size(), view.size());
    EXPECT_EQ(cv::norm(back, view, cv::NORM_INF), 0.0);
}

TEST(Pgm, SixteenBitIsScaled) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    cv::Mat w(1, 4, CV_16UC1);
    w.at<std::uint16_t>(0) = 0;
    w.at<std::uint16_t>(1) = 65535;
    w.at<std::uint16_t>(2) = 32768;
    w.at<std::uint16_t>(3) = 257;
    write_pgm(dir / "w.pgm", w);
    const cv::Mat g = read_luma(dir / "w.pgm");
    EXPECT_EQ(g.at<std::uint8_t>(0), 0);
    EXPECT_EQ(g.at<std::uint8_t>(1), 255);
    EXPECT_EQ(g.at<std::uint8_t>(2), 128);
    EXPECT_EQ(g.at<std::uint8_t>(3), 1);
    // 10-bit maxval with a comment in the header, big-endian samples.
    write_bytes(dir / "ten.pgm",
                std::string("P5\n# ten bit\n2 1\n1023\n") + std::string("\x03\xFF\x02\x00", 4));
    const cv::Mat t = read_luma(dir / "ten.pgm");
    EXPECT_EQ(t.at<std::uint8_t>(0), 255);
    EXPECT_EQ(t.at<std::uint8_t>(1), 128);  // 512 * 255 / 1023 = 127.6
}

TEST(Pgm, TruncatedAndBadHeaders) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    write_bytes(dir / "t.pgm", "P5\n4 4\n255\n0123456789");
    expect_image_error([&] { read_luma(dir / "t.pgm"); }, dir / "t.pgm", "truncated PGM");
    write_bytes(dir / "h.pgm", "P5\n4");
    expect_image_error([&] { read_luma(dir / "h.pgm"); }, dir / "h.pgm", "truncated PNM header");
    write_bytes(dir / "m.pgm", "P5\n1 1\n70000\n\0\0");
    expect_image_error([&] { read_luma(dir / "m.pgm"); }, dir / "m.pgm", "maxval");
    write_bytes(dir / "z.pgm", "P5\n0 4\n255\n");
    expect_image_error([&] { read_luma(dir / "z.pgm"); }, dir / "z.pgm", "out of range");
    write_bytes(dir / "huge.pgm", "P5\n100000 100000\n255\n");
    expect_image_error([&] { read_luma(dir / "huge.pgm"); }, dir / "huge.pgm", "out of range");
}

TEST(Ppm, LumaUsesBt601IntegerWeights) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    cv::Mat bgr(1, 5, CV_8UC3);
    bgr.at<cv::Vec3b>(0) = {0, 0, 255};      // red
    bgr.at<cv::Vec3b>(1) = {0, 255, 0};      // green
    bgr.at<cv::Vec3b>(2) = {255, 0, 0};      // blue
    bgr.at<cv::Vec3b>(3) = {255, 255, 255};  // white
    bgr.at<cv::Vec3b>(4) = {10, 100, 200};
    write_ppm(dir / "c.ppm", bgr);
    const cv::Mat y = read_luma(dir / "c.ppm");
    EXPECT_EQ(y.at<std::uint8_t>(0), (77 * 255 + 128) >> 8);
    EXPECT_EQ(y.at<std::uint8_t>(1), (150 * 255 + 128) >> 8);
    EXPECT_EQ(y.at<std::uint8_t>(2), (29 * 255 + 128) >> 8);
    EXPECT_EQ(y.at<std::uint8_t>(3), 255);
    EXPECT_EQ(y.at<std::uint8_t>(4), (77 * 200 + 150 * 100 + 29 * 10 + 128) >> 8);
    write_bytes(dir / "t.ppm", "P6\n2 2\n255\nabc");
    expect_image_error([&] { read_luma(dir / "t.ppm"); }, dir / "t.ppm", "truncated PPM");
}

TEST(Jpeg, WriteReadRoundTrip) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    cv::Mat g(64, 96, CV_8UC1);
    for (int y = 0; y < g.rows; ++y)
        for (int x = 0; x < g.cols; ++x) g.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(x * 2 + y);
    write_jpeg(dir / "g.jpg", g, 95);
    const cv::Mat back = read_luma(dir / "g.jpg");
    ASSERT_EQ(back.size(), g.size());
    EXPECT_LE(cv::norm(back, g, cv::NORM_INF), 4.0);
    // Colour: the decoded Y plane matches the BT.601 luma of the source colours.
    cv::Mat bgr(64, 64, CV_8UC3, cv::Scalar(40, 120, 200));
    write_jpeg(dir / "c.jpg", bgr, 95);
    const cv::Mat y = read_luma(dir / "c.jpg");
    EXPECT_NEAR(cv::mean(y)[0], 0.299 * 200 + 0.587 * 120 + 0.114 * 40, 1.5);
    EXPECT_THROW(write_jpeg(dir / "q.jpg", g, 0), std::invalid_argument);
    EXPECT_THROW(write_jpeg(dir / "f.jpg", cv::Mat(4, 4, CV_32FC1), 90), std::invalid_argument);
    expect_image_error([&] { write_jpeg(dir / "no" / "such" / "dir.jpg", g, 90); },
                       dir / "no" / "such" / "dir.jpg", "cannot create");
}

TEST(Jpeg, DecoderReusesTheBuffer) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00001.jpg");
    JpegDecoder dec;
    const std::string a = facecap::test::read_file(franck(0)), b = facecap::test::read_file(franck(1));
    cv::Mat out;
    dec.decode_luma(reinterpret_cast<const std::uint8_t*>(a.data()), a.size(), "a", out);
    const std::uint8_t* first = out.data;
    dec.decode_luma(reinterpret_cast<const std::uint8_t*>(b.data()), b.size(), "b", out);
    EXPECT_EQ(out.data, first);
    EXPECT_EQ(cv::norm(out, read_luma(franck(1)), cv::NORM_INF), 0.0);
    EXPECT_EQ(dec.peek_size(reinterpret_cast<const std::uint8_t*>(a.data()), a.size(), "a"),
              cv::Size(720, 576));
}

// ---- Y4M ----

TEST(Y4m, MonoAnd420RoundTripOfRealFrames) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00002.jpg");
    const fs::path dir = facecap::test::fresh_temp_dir();
    std::vector<cv::Mat> frames;
    for (int i = 0; i < 3; ++i) frames.push_back(read_luma(franck(i)));
    for (auto chroma : {Y4mWriter::Chroma::mono, Y4mWriter::Chroma::yuv420}) {
        const fs::path file = dir / (chroma == Y4mWriter::Chroma::mono ? "m.y4m" : "c.y4m");
        {
            Y4mWriter w(file, 720, 576, 25, 1, chroma);
            for (const auto& f : frames) w.write(f);
            w.close();
            EXPECT_EQ(w.frames_written(), 3u);
        }
        const std::size_t per_frame = 6 + 720 * 576 * (chroma == Y4mWriter::Chroma::mono ? 1 : 3) / 2 *
                                              (chroma == Y4mWriter::Chroma::mono ? 2 : 1);
        Y4mReader r(file);
        EXPECT_EQ(r.header().width, 720);
        EXPECT_EQ(r.header().height, 576);
        EXPECT_DOUBLE_EQ(r.header().fps(), 25.0);
        EXPECT_EQ(r.header().colorspace, chroma == Y4mWriter::Chroma::mono ? "mono" : "420jpeg");
        EXPECT_EQ(fs::file_size(file) - 3 * per_frame,
                  std::string("YUV4MPEG2 W720 H576 F25:1 Ip A1:1 C").size() +
                      (chroma == Y4mWriter::Chroma::mono ? 4 : 7) + 1);
        cv::Mat f;
        for (int i = 0; i < 3; ++i) {
            ASSERT_TRUE(r.read(f));
            EXPECT_EQ(cv::norm(f, frames[i], cv::NORM_INF), 0.0) << i;
        }
        EXPECT_FALSE(r.read(f));
        r.rewind();
        ASSERT_TRUE(r.read(f));
        EXPECT_EQ(cv::norm(f, frames[0], cv::NORM_INF), 0.0);
        EXPECT_EQ(r.frames_read(), 1u);
    }
}

TEST(Y4m, HeaderParsing) {
    auto h = parse_y4m_header("YUV4MPEG2 W321 H241 F30000:1001 Ip A128:117 C420mpeg2 XYSCSS=420MPEG2", "x");
    EXPECT_EQ(h.width, 321);
    EXPECT_EQ(h.height, 241);
    EXPECT_NEAR(h.fps(), 29.97, 0.001);
    EXPECT_EQ(h.aspect_num, 128);
    EXPECT_EQ(h.frame_bytes(), 321u * 241 + 2u * 161 * 121);
    h = parse_y4m_header("YUV4MPEG2 W8 H2", "x");  // defaults
    EXPECT_EQ(h.colorspace, "420jpeg");
    EXPECT_EQ(h.fps_num, 25);
    h = parse_y4m_header("YUV4MPEG2 W8 H2 C420p10", "x");
    EXPECT_EQ(h.bit_depth, 10);
    EXPECT_EQ(h.frame_bytes(), 2u * (16 + 8));
    h = parse_y4m_header("YUV4MPEG2 W8 H2 C411", "x");
    EXPECT_EQ(h.frame_bytes(), 16u + 2 * 2 * 2);
    h = parse_y4m_header("YUV4MPEG2 W8 H2 C444alpha", "x");
    EXPECT_EQ(h.frame_bytes(), 16u * 4);
    h = parse_y4m_header("YUV4MPEG2 W8 H2 Cmono16", "x");
    EXPECT_EQ(h.frame_bytes(), 32u);

    auto refused = [](const std::string& line, const std::string& needle) {
        try {
            parse_y4m_header(line, "f.y4m");
            ADD_FAILURE() << "accepted: " << line;
        } catch (const ImageError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("f.y4m"), std::string::npos) << e.what();
        }
    };
    refused("YUV4MPEG2 W8 H2 It", "progressive");
    refused("YUV4MPEG2 W8 H2 Cnv12", "Cnv12");
    refused("YUV4MPEG2 W8 H2 F25", "F25");
    refused("YUV4MPEG2 W8 H2 F0:1", "F0:1");
    refused("YUV4MPEG2 W8", "W or H");
    refused("YUV4MPEG2 W-8 H2", "W-8");
    refused("YUV4MPEG2 W8 H2 Q7", "unknown tag");
    refused("YUV4MPEG1 W8 H2", "not a Y4M");
}

TEST(Y4m, HighBitDepthAndHandWrittenStream) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    // 2x2 mono10: 1023 -> 255, 512 -> 128, 4 -> 1, 0 -> 0 (little-endian samples).
    std::string s = "YUV4MPEG2 W2 H2 F60:1 Cmono10\nFRAME Ixyz\n";
    s += std::string("\xFF\x03\x00\x02\x04\x00\x00\x00", 8);
    write_bytes(dir / "d.y4m", s);
    Y4mReader r(dir / "d.y4m");
    EXPECT_DOUBLE_EQ(r.header().fps(), 60.0);
    cv::Mat f;
    ASSERT_TRUE(r.read(f));
    EXPECT_EQ(f.at<std::uint8_t>(0, 0), 255);
    EXPECT_EQ(f.at<std::uint8_t>(0, 1), 128);
    EXPECT_EQ(f.at<std::uint8_t>(1, 0), 1);
    EXPECT_EQ(f.at<std::uint8_t>(1, 1), 0);
    EXPECT_FALSE(r.read(f));
}

TEST(Y4m, TruncatedAndBadStreams) {
    const fs::path dir = facecap::test::fresh_temp_dir();
    write_bytes(dir / "t.y4m", "YUV4MPEG2 W4 H2 Cmono\nFRAME\n12345678FRAME\n1234");
    {
        Y4mReader r(dir / "t.y4m");
        cv::Mat f;
        ASSERT_TRUE(r.read(f));
        EXPECT_EQ(f.at<std::uint8_t>(1, 3), '8');
        EXPECT_FALSE(r.read(f));  // the cut frame ends the stream; the complete one was kept
        EXPECT_EQ(r.cut(), "frame 1 is cut (4 of 8 bytes)");
        EXPECT_EQ(r.frames_read(), 1u);
        EXPECT_FALSE(r.read(f));
        r.rewind();  // the complete frame reads again after a rewind
        EXPECT_TRUE(r.cut().empty());
        ASSERT_TRUE(r.read(f));
        EXPECT_FALSE(r.read(f));
        EXPECT_FALSE(r.cut().empty());
    }
    write_bytes(dir / "m.y4m", "YUV4MPEG2 W4 H2 Cmono\nFRAME\n12345678FRA");  // cut inside the marker
    {
        Y4mReader r(dir / "m.y4m");
        cv::Mat f;
        ASSERT_TRUE(r.read(f));
        EXPECT_FALSE(r.read(f));
        EXPECT_EQ(r.cut(), "frame 1 is cut (FRAME line has no newline)");
    }
    write_bytes(dir / "b.y4m", "YUV4MPEG2 W4 H2 Cmono\nFRAME\n12345678FRAMX\n12345678");
    {
        Y4mReader r(dir / "b.y4m");
        cv::Mat f;
        ASSERT_TRUE(r.read(f));
        expect_image_error([&] { r.read(f); }, dir / "b.y4m", "bad Y4M frame marker");
    }
    write_bytes(dir / "c.y4m", "YUV4MPEG2 W4 H2 C420jpeg\nFRAME\n12345678");  // chroma missing
    {
        Y4mReader r(dir / "c.y4m");
        cv::Mat f;
        EXPECT_FALSE(r.read(f));
        EXPECT_EQ(r.cut(), "frame 0 is cut (8 of 12 bytes)");
    }
    expect_image_error([&] { Y4mReader r(dir / "none.y4m"); }, dir / "none.y4m", "file not found");
    write_bytes(dir / "j.y4m", "\xFF\xD8\xFF\xE0 not y4m\n");
    expect_image_error([&] { Y4mReader r(dir / "j.y4m"); }, dir / "j.y4m", "not a Y4M");
    write_bytes(dir / "e.y4m", "");
    expect_image_error([&] { Y4mReader r(dir / "e.y4m"); }, dir / "e.y4m", "empty file");
    Y4mWriter w(dir / "w.y4m", 4, 2, 25, 1);
    EXPECT_THROW(w.write(cv::Mat(3, 4, CV_8UC1)), std::invalid_argument);
}
