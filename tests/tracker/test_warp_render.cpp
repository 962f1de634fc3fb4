// Renderer: exact identity rendering, render-then-warp round trips at random poses, culling, z-buffer.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "facecap/tracker/render.hpp"
#include "facecap/tracker/warp.hpp"
#include "test_data.hpp"
#include "warp_test_support.hpp"

namespace ft = facecap::tracker;
namespace wt = facecap::warptest;
using facecap::test::data_dir;

namespace {

class Render : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
        model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    }
    ft::CandideModel model;
};

}  // namespace

TEST_F(Render, IdentityPlacementDrawsTheTextureOnExactlyTheMask) {
    for (bool eyes : {false, true}) {
        const auto face = ft::NormalizedFace::frontal(model, {.fill_eye_openings = eyes});
        const cv::Mat tex = wt::noise_image(face.width(), face.height(), 21);
        cv::Mat frame(120, 100, CV_8UC1, cv::Scalar(0));
        Eigen::Matrix2Xd v = face.vertices();
        v.row(0).array() += 17;
        v.row(1).array() += 23;
        cv::Mat drawn(frame.size(), CV_8UC1, cv::Scalar(0));
        const auto stats = ft::render_face(tex, face, v, frame);
        EXPECT_EQ(stats.culled_triangles, 0);
        // The renderer's and the LUT's rasterisations agree pixel for pixel; texture values come through
        // exactly. (Triangles cut by the crop are drawn whole: rows above the crop are not compared.)
        EXPECT_GE(stats.pixels, face.pixel_count());
        const cv::Mat mask = face.mask();
        for (int y = 23; y < frame.rows; ++y)
            for (int x = 0; x < frame.cols; ++x) {
                const int u = x - 17, w = y - 23;
                const bool in =
                    u >= 0 && w >= 0 && u < face.width() && w < face.height() && mask.at<std::uint8_t>(w, u);
                if (in)
                    ASSERT_EQ(frame.at<std::uint8_t>(y, x), tex.at<std::uint8_t>(w, u)) << x << "," << y;
                else
                    ASSERT_EQ(frame.at<std::uint8_t>(y, x), 0) << x << "," << y;
            }
    }
}

TEST_F(Render, RenderThenWarpReturnsTheTextureAtRandomPoses) {
    const auto face = ft::NormalizedFace::frontal(model);
    const auto lut = ft::BaryLut::build(face);
    ft::ShapedModel shaped(model, std::vector<double>{}, ft::AuSelection::thesis_six(model));
    const cv::Mat tex = wt::smooth_texture(face.width(), face.height(), 5, 10.0);
    const std::vector<float> truth = lut.from_image(tex);
    const cv::Mat white(face.height(), face.width(), CV_8UC1, cv::Scalar(255));
    const cv::Mat black(576, 720, CV_8UC1, cv::Scalar(0));
    const cv::Mat background = wt::noise_image(720, 576, 99);
    wt::Lcg rng(2024);
    const int n = lut.pixel_count();
    double worst_f = 0, worst_q = 0, sum_f = 0;
    long count = 0;
    for (int trial = 0; trial < 20; ++trial) {
        ft::FaceParams p;
        p.pose = {rng.uniform(-10, 10),  rng.uniform(-12, 12),  rng.uniform(-30, 30),
                  rng.uniform(130, 200), rng.uniform(300, 420), rng.uniform(250, 320)};
        for (int k = 0; k < 6; ++k) p.alpha.push_back(rng.uniform(0.0, 0.25));  // >= 0: the lips do not fold
        const cv::Mat frame = ft::render_synthetic_frame(tex, face, shaped, p, background);
        // Samples whose four bilinear taps are all drawn by the face: the others see the background (face
        // outline, the opened mouth) and are not expected to return the texture.
        const cv::Mat covered = ft::render_synthetic_frame(white, face, shaped, p, black);
        const Eigen::Matrix2Xd v = shaped.project(p);
        std::vector<float> out(static_cast<std::size_t>(n));
        std::vector<std::int16_t> q(static_cast<std::size_t>(n));
        ASSERT_TRUE(ft::warp_float_bilinear(frame, v, lut, out.data()).ok());
        const auto rq = ft::warp_fixed(frame, ft::vertices_to_q16(v), lut, q.data());
        ASSERT_TRUE(rq.ok());
        EXPECT_EQ(rq.out_of_frame, 0);
        for (int i = 0; i < n; ++i) {
            const auto& t = lut.triangles()[lut.pixel_triangle()[static_cast<std::size_t>(i)]].vertices;
            const auto& w = lut.pixel_weights()[static_cast<std::size_t>(i)];
            const Eigen::Vector2d src = w[0] * v.col(t[0]) + w[1] * v.col(t[1]) + w[2] * v.col(t[2]);
            const int x0 = static_cast<int>(std::floor(src.x())), y0 = static_cast<int>(std::floor(src.y()));
            if (!covered.at<std::uint8_t>(y0, x0) || !covered.at<std::uint8_t>(y0, x0 + 1) ||
                !covered.at<std::uint8_t>(y0 + 1, x0) || !covered.at<std::uint8_t>(y0 + 1, x0 + 1))
                continue;
            const double ef = std::abs(out[static_cast<std::size_t>(i)] - truth[static_cast<std::size_t>(i)]);
            const double eq =
                std::abs(q[static_cast<std::size_t>(i)] / 16.0 - truth[static_cast<std::size_t>(i)]);
            worst_f = std::max(worst_f, ef);
            worst_q = std::max(worst_q, eq);
            sum_f += ef;
            ++count;
        }
    }
    // Rendering rounds to whole grey levels (0.5) and both steps interpolate a smooth texture.
    EXPECT_LT(worst_f, 2.0);
    EXPECT_LT(worst_q, 2.0);
    EXPECT_LT(sum_f / static_cast<double>(count), 0.4);
    std::printf(
        "render->warp round trip: max %.3f (fixed %.3f), mean %.4f grey levels over %ld of %d samples\n",
        worst_f, worst_q, sum_f / static_cast<double>(count), count, 20 * n);
    EXPECT_GT(count, 20 * n * 9 / 10);
    RecordProperty("roundtrip_max", std::to_string(worst_f));
}

TEST_F(Render, MirroredMeshIsCulledAsBackFacing) {
    const auto face = ft::NormalizedFace::frontal(model);
    const cv::Mat tex(face.height(), face.width(), CV_8UC1, cv::Scalar(200));
    cv::Mat frame(200, 200, CV_8UC1, cv::Scalar(7));
    Eigen::Matrix2Xd v = 2.0 * face.vertices();
    v.row(0) = 150.0 - v.row(0).array();  // mirrored left-right: every winding flips
    const auto stats = ft::render_face(tex, face, v, frame);
    EXPECT_EQ(stats.pixels, 0);
    EXPECT_EQ(stats.culled_triangles, face.triangle_count());
    EXPECT_EQ(cv::countNonZero(frame != 7), 0);
}

TEST_F(Render, ZBufferKeepsTheNoseInFrontOfTheCheek) {
    // Texture: dark, with a bright disc around the nose tip (vertex 5). Turned 35 degrees, the nose overlaps
    // the cheek in the image; with depth the nose tip's pixel must show the nose.
    const auto face = ft::NormalizedFace::frontal(model);
    cv::Mat tex(face.height(), face.width(), CV_8UC1, cv::Scalar(40));
    cv::circle(tex,
               cv::Point(static_cast<int>(std::lround(face.vertices()(0, 5))),
                         static_cast<int>(std::lround(face.vertices()(1, 5)))),
               3, cv::Scalar(220), cv::FILLED);
    ft::ShapedModel shaped(model, std::vector<double>{}, ft::AuSelection::thesis_six(model));
    ft::FaceParams p;
    p.pose = {0, 35, 0, 200, 320, 260};
    p.alpha.assign(6, 0.0);
    const cv::Mat bg(520, 640, CV_8UC1, cv::Scalar(0));
    const cv::Mat frame = ft::render_synthetic_frame(tex, face, shaped, p, bg);
    const Eigen::Matrix2Xd v = shaped.project(p);
    const int nx = static_cast<int>(std::lround(v(0, 5))), ny = static_cast<int>(std::lround(v(1, 5)));
    EXPECT_GT(frame.at<std::uint8_t>(ny, nx), 180);
    // Background untouched outside the face.
    EXPECT_EQ(frame.at<std::uint8_t>(5, 5), 0);
    EXPECT_EQ(frame.at<std::uint8_t>(515, 635), 0);
}

TEST_F(Render, BadInputThrows) {
    const auto face = ft::NormalizedFace::frontal(model);
    const cv::Mat tex(face.height(), face.width(), CV_8UC1, cv::Scalar(1));
    cv::Mat frame(50, 50, CV_8UC1);
    EXPECT_THROW(ft::render_face(cv::Mat(10, 10, CV_8UC1), face, face.vertices(), frame),
                 std::invalid_argument);
    EXPECT_THROW(ft::render_face(tex, face, face.vertices().leftCols(3), frame), std::invalid_argument);
    cv::Mat colour(50, 50, CV_8UC3);
    EXPECT_THROW(ft::render_face(tex, face, face.vertices(), colour), std::invalid_argument);
    std::vector<double> depth(3);
    EXPECT_THROW(ft::render_face(tex, face, face.vertices(), frame, depth), std::invalid_argument);
    // Vertices far away or NaN are skipped, not drawn.
    Eigen::Matrix2Xd nan = face.vertices();
    nan.setConstant(std::nan(""));
    EXPECT_EQ(ft::render_face(tex, face, nan, frame).pixels, 0);
}
