// Debug overlay: the wireframe lands on the projected vertices and edges, and nowhere else.
#include <gtest/gtest.h>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/overlay.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

TEST(Overlay, WireframeCoversVerticesAndEdgeMidpointsOnly) {
    FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
    const auto model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    const Eigen::Matrix2Xd v = ft::project_weak(ft::deform_full(model, {}, {}), {0, 0, 0, 150, 320, 240});
    cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(0));
    ft::draw_wireframe(grey, v, model, cv::Scalar(255));
    for (int i = 0; i < model.vertex_count(); ++i)
        EXPECT_GT(grey.at<std::uint8_t>(static_cast<int>(std::lround(v(1, i))),
                                        static_cast<int>(std::lround(v(0, i)))),
                  0)
            << "vertex " << i;
    const auto& f = model.faces[40];
    const Eigen::Vector2d mid = (v.col(f[0]) + v.col(f[1])) / 2;
    EXPECT_GT(
        grey.at<std::uint8_t>(static_cast<int>(std::lround(mid.y())), static_cast<int>(std::lround(mid.x()))),
        0);
    // Far from the face nothing is drawn.
    EXPECT_EQ(cv::countNonZero(grey(cv::Rect(0, 0, 100, 100))), 0);
    EXPECT_EQ(cv::countNonZero(grey(cv::Rect(540, 380, 100, 100))), 0);

    cv::Mat bgr(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
    ft::draw_wireframe(bgr, v, model, cv::Scalar(0, 255, 0), 1, {40});
    ft::draw_points(bgr, v, cv::Scalar(0, 0, 255), 2, {5});
    const cv::Vec3b nose =
        bgr.at<cv::Vec3b>(static_cast<int>(std::lround(v(1, 5))), static_cast<int>(std::lround(v(0, 5))));
    EXPECT_GT(nose[2], 100);
    EXPECT_EQ(nose[1], 0);
    const cv::Vec3b edge =
        bgr.at<cv::Vec3b>(static_cast<int>(std::lround(mid.y())), static_cast<int>(std::lround(mid.x())));
    EXPECT_GT(edge[1], 0);
    // Only one face drawn: a vertex not on face 40 stays dark.
    EXPECT_EQ(bgr.at<cv::Vec3b>(static_cast<int>(std::lround(v(1, 10))),
                                static_cast<int>(std::lround(v(0, 10))))[1],
              0);
}

TEST(Overlay, BadInputThrows) {
    FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
    const auto model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    const Eigen::Matrix2Xd v = Eigen::Matrix2Xd::Zero(2, model.vertex_count());
    cv::Mat f32(10, 10, CV_32F);
    EXPECT_THROW(ft::draw_wireframe(f32, v, model, cv::Scalar(1)), std::invalid_argument);
    cv::Mat grey(10, 10, CV_8UC1);
    EXPECT_THROW(ft::draw_wireframe(grey, v.leftCols(4), model, cv::Scalar(1)), std::invalid_argument);
    EXPECT_THROW(ft::draw_wireframe(grey, v, model, cv::Scalar(1), 1, {9999}), std::invalid_argument);
    EXPECT_THROW(ft::draw_points(grey, v, cv::Scalar(1), 2, {-1}), std::invalid_argument);
}
