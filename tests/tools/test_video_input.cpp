// Video and PNG inputs of the host tools (issue 21): PNG frames decode to exactly the JPEG's luma and a
// folder of them is a sequence; an FFV1 MKV made by the ffmpeg CLI from the same luma decodes to it exactly,
// H.264/MPEG-4 files within a codec's loss; the overlay video writer round-trips; bad files fail naming the
// file.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <png.h>
#include <opencv2/core.hpp>

#include "facecap/hal/image_io.hpp"
#include "png_io.hpp"
#include "sequence.hpp"
#include "test_data.hpp"
#include "video_io.hpp"

namespace {
namespace fs = std::filesystem;
using facecap::hal::ImageError;
using facecap::tools::FrameSelection;
using facecap::tools::Sequence;

constexpr int kFrames = 20;

fs::path work_root() {
    return fs::temp_directory_path() / ("facecap_video_input_" + std::to_string(::getpid()));
}

// The media the tests write are removed at the end.
class RemoveWorkDir : public ::testing::Environment {
  public:
    void TearDown() override { fs::remove_all(work_root()); }
};
::testing::Environment* const kRemoveWorkDir = ::testing::AddGlobalTestEnvironment(new RemoveWorkDir);

fs::path work_dir(const std::string& name) {
    const fs::path d = work_root() / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

// libpng's simplified writer (an encoder independent of the libspng reader under test). `format`:
// PNG_FORMAT_*.
void write_png(const fs::path& file, const cv::Mat& m, png_uint_32 format) {
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    img.width = static_cast<png_uint_32>(m.cols);
    img.height = static_cast<png_uint_32>(m.rows);
    img.format = format;
    ASSERT_TRUE(png_image_write_to_file(&img, file.c_str(), 0, m.data,
                                        static_cast<png_int_32>(m.step[0] / m.elemSize1()), nullptr))
        << img.message;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
    return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

std::string stem(int i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "franck_%05d", i);
    return buf;
}

// The first kFrames Talking Face frames as the JPEG sequence reads them.
Sequence talking_face() {
    return Sequence::open(facecap::test::data_dir() / "talking_face", FrameSelection{0, kFrames, 1});
}

TEST(PngInput, FolderOfPngsIsTheJpegSequenceExactly) {
    if (!facecap::tools::png_supported()) GTEST_SKIP() << "built without libspng";
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const Sequence jpg = talking_face();
    const fs::path dir = work_dir("png");
    fs::create_directories(dir / "images");
    fs::create_symlink(facecap::test::data_dir() / "talking_face" / "points", dir / "points");
    for (const auto& it : jpg.items())
        write_png(dir / "images" / (it.stem + ".png"), jpg.load_image(it), PNG_FORMAT_GRAY);

    const Sequence png = Sequence::open(dir, FrameSelection{});
    ASSERT_EQ(png.items().size(), jpg.items().size());
    for (std::size_t i = 0; i < png.items().size(); ++i) {
        const auto& a = jpg.items()[i];
        const auto& b = png.items()[i];
        EXPECT_EQ(b.stem, a.stem);
        ASSERT_TRUE(b.landmarks) << b.stem;
        EXPECT_EQ(b.landmarks->filename(), a.landmarks->filename());
        EXPECT_TRUE(same(png.load_image(b), jpg.load_image(a))) << b.stem;
    }
}

TEST(PngInput, ColourAndSixteenBitFollowTheReadersConventions) {
    if (!facecap::tools::png_supported()) GTEST_SKIP() << "built without libspng";
    const fs::path dir = work_dir("png_formats");
    cv::Mat bgr(37, 53, CV_8UC3), deep(29, 31, CV_16UC1);
    cv::randu(bgr, 0, 256);
    cv::randu(deep, 0, 65536);
    // RGB PNG against the PPM reader's BT.601 integer luma of the same pixels.
    cv::Mat rgb;
    cv::Mat channels[3];
    cv::split(bgr, channels);
    std::swap(channels[0], channels[2]);
    cv::merge(channels, 3, rgb);
    write_png(dir / "c.png", rgb, PNG_FORMAT_RGB);
    facecap::hal::write_ppm(dir / "c.ppm", bgr);
    EXPECT_TRUE(same(facecap::tools::read_png_luma(dir / "c.png"), facecap::hal::read_luma(dir / "c.ppm")));
    // 16-bit grey against the 16-bit PGM reader (v * 255 / 65535, rounded).
    write_png(dir / "d.png", deep, PNG_FORMAT_LINEAR_Y);
    facecap::hal::write_pgm(dir / "d.pgm", deep);
    EXPECT_TRUE(same(facecap::tools::read_png_luma(dir / "d.png"), facecap::hal::read_luma(dir / "d.pgm")));
}

TEST(PngInput, TruncatedOrFakePngFailsNamingTheFile) {
    if (!facecap::tools::png_supported()) GTEST_SKIP() << "built without libspng";
    const fs::path dir = work_dir("png_bad");
    cv::Mat grey(64, 64, CV_8UC1);
    cv::randu(grey, 0, 256);
    write_png(dir / "whole.png", grey, PNG_FORMAT_GRAY);
    const std::string bytes = facecap::test::read_file(dir / "whole.png");
    std::ofstream(dir / "cut.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    std::ofstream(dir / "fake.png", std::ios::binary) << "GIF89a not a png at all";
    for (const char* name : {"cut.png", "fake.png"}) {
        try {
            facecap::tools::read_png_luma(dir / name);
            ADD_FAILURE() << name << " was accepted";
        } catch (const ImageError& e) {
            EXPECT_EQ(e.file(), (dir / name).string());
        }
    }
}

// Runs the ffmpeg CLI (found at configure time) on the luma frames written as PGMs: an encoder independent of
// the reader under test.
std::string ffmpeg_cli() {
    return FACECAP_FFMPEG_CLI;
}

fs::path encode(const fs::path& pgm_dir, const fs::path& out, const std::string& codec_args) {
    const std::string cmd = ffmpeg_cli() + " -nostdin -loglevel error -y -framerate 25 -start_number 0 -i '" +
                            (pgm_dir / "franck_%05d.pgm").string() + "' " + codec_args + " '" + out.string() +
                            "'";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return out;
}

class VideoInput : public ::testing::Test {
  protected:
    void SetUp() override {
        if (!facecap::tools::video_supported()) GTEST_SKIP() << "built without FFmpeg";
        if (ffmpeg_cli().empty())
            GTEST_SKIP() << "no ffmpeg CLI found at configure time (Debian package ffmpeg)";
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
        dir_ = work_dir("video");
        fs::create_directories(dir_ / "pgm");
        fs::create_symlink(facecap::test::data_dir() / "talking_face" / "points", dir_ / "points");
        const Sequence jpg = talking_face();
        for (const auto& it : jpg.items()) {
            frames_.push_back(jpg.load_image(it));
            facecap::hal::write_pgm(dir_ / "pgm" / (it.stem + ".pgm"), frames_.back());
        }
    }
    fs::path dir_;
    std::vector<cv::Mat> frames_;
};

TEST_F(VideoInput, LosslessMkvIsTheJpegSequenceExactly) {
    const fs::path mkv = encode(dir_ / "pgm", dir_ / "franck.mkv", "-c:v ffv1 -pix_fmt gray");
    const Sequence seq = Sequence::open(mkv, FrameSelection{});
    EXPECT_TRUE(seq.is_video());
    EXPECT_EQ(seq.fps_num() / seq.fps_den(), 25);
    ASSERT_EQ(seq.items().size(), static_cast<std::size_t>(kFrames));
    for (int i = 0; i < kFrames; ++i) {
        const auto& it = seq.items()[static_cast<std::size_t>(i)];
        EXPECT_EQ(it.stem, stem(i));  // CLIP_NNNNN: the frame numbers, the Talking Face stems for franck.mkv
        ASSERT_TRUE(it.landmarks) << it.stem;
        EXPECT_EQ(it.landmarks->filename(), stem(i) + ".pts");
        EXPECT_TRUE(same(seq.load_image(it), frames_[static_cast<std::size_t>(i)])) << it.stem;
    }
    // Going back (a new decoder) and a selection with a step give the same frames.
    EXPECT_TRUE(same(seq.load_image(seq.items()[3]), frames_[3]));
    const Sequence every5 = Sequence::open(mkv, FrameSelection{2, -1, 5});
    ASSERT_EQ(every5.items().size(), 4u);
    for (std::size_t k = 0; k < 4; ++k) {
        EXPECT_EQ(every5.items()[k].stem, stem(2 + 5 * static_cast<int>(k)));
        EXPECT_TRUE(same(every5.load_image(every5.items()[k]), frames_[2 + 5 * k]));
    }
}

TEST_F(VideoInput, LossyMp4AndMovDecodeWithinTheCodecsLoss) {
    for (const auto& [name, args] :
         {std::pair<std::string, std::string>{"franck.mp4", "-c:v libx264 -crf 12 -pix_fmt yuv420p"},
          {"franck.mov", "-c:v mpeg4 -q:v 2 -pix_fmt yuv420p"}}) {
        const Sequence seq = Sequence::open(encode(dir_ / "pgm", dir_ / name, args), FrameSelection{});
        ASSERT_EQ(seq.items().size(), static_cast<std::size_t>(kFrames)) << name;
        for (int i = 0; i < kFrames; ++i) {
            const cv::Mat got = seq.load_image(seq.items()[static_cast<std::size_t>(i)]);
            ASSERT_EQ(got.size(), frames_[0].size()) << name;
            const double psnr = cv::PSNR(got, frames_[static_cast<std::size_t>(i)]);
            EXPECT_GT(psnr, 40.0) << name << " frame "
                                  << i;  // grey -> limited-range YUV -> grey, plus the codec
        }
    }
}

TEST_F(VideoInput, CutMkvKeepsItsCompleteFramesOrFailsNamingTheFile) {
    const fs::path mkv = encode(dir_ / "pgm", dir_ / "franck.mkv", "-c:v ffv1 -pix_fmt gray");
    const std::string bytes = facecap::test::read_file(mkv);
    const fs::path cut = dir_ / "cut.mkv";
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    const Sequence seq = Sequence::open(cut, FrameSelection{});
    EXPECT_GT(seq.items().size(), 0u);
    EXPECT_LT(seq.items().size(), static_cast<std::size_t>(kFrames));
    int good = 0;
    for (std::size_t i = 0; i < seq.items().size(); ++i) {
        try {
            EXPECT_TRUE(same(seq.load_image(seq.items()[i]), frames_[i])) << i;
            ++good;
        } catch (const ImageError& e) {
            EXPECT_EQ(e.file(), cut.string());
        }
    }
    EXPECT_GE(good, static_cast<int>(seq.items().size()) - 1);  // at most the frame at the cut is lost
}

TEST_F(VideoInput, WriterRoundTripsLosslessAndRefusesBadInput) {
    // The overlay writer: colour frames in FFV1 (lossless) come back as their BT.601 luma within rounding.
    const fs::path out = dir_ / "written.mkv";
    {
        facecap::tools::VideoWriter w(out, frames_[0].size(), 25, 1, "ffv1");
        for (const auto& f : frames_) w.write(f);
        w.close();
        EXPECT_EQ(w.frames_written(), kFrames);
    }
    const Sequence seq = Sequence::open(out, FrameSelection{});
    ASSERT_EQ(seq.items().size(), static_cast<std::size_t>(kFrames));
    for (int i = 0; i < kFrames; ++i)
        EXPECT_LE(cv::norm(seq.load_image(seq.items()[static_cast<std::size_t>(i)]),
                           frames_[static_cast<std::size_t>(i)], cv::NORM_INF),
                  2.0);  // grey -> yuv420p (limited range) -> grey
    // A text file named .mp4 fails naming the file.
    std::ofstream(dir_ / "text.mp4") << "not a video";
    EXPECT_THROW(Sequence::open(dir_ / "text.mp4", FrameSelection{}), std::runtime_error);
    try {
        Sequence::open(dir_ / "text.mp4", FrameSelection{});
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("text.mp4"), std::string::npos) << e.what();
    }
    EXPECT_THROW(facecap::tools::VideoWriter(dir_ / "x.mkv", frames_[0].size(), 25, 1, "no_such_codec"),
                 ImageError);
    facecap::tools::VideoWriter w(dir_ / "y.mkv", {64, 48}, 25, 1, "ffv1");
    EXPECT_THROW(w.write(frames_[0]), ImageError);  // another size
}

}  // namespace
