// Calibration: the Brown-Conrady model and its inverse, OpenCV/Bouguet import, and undistortion that
// straightens the lines of a grid rendered with known distortion (residual curvature measured).
#include <fstream>

#include <gtest/gtest.h>

#include "facecap/board/calibration.hpp"
#include "facecap/board/factory.hpp"

using namespace facecap;
using board::Calibration;

namespace {

Calibration test_camera() {
    Calibration c;
    c.image_size = {640, 480};
    c.fc = {520, 510};
    c.cc = {318.5, 242.25};
    c.alpha_c = 0.001;
    c.kc = {-0.28, 0.09, 0.0012, -0.0008, 0.0};
    return c;
}

// A real (distorted) image of dark lines every `spacing` pixels of the ideal camera (vertical ones, and
// horizontal ones too with `grid`): each real pixel looks up where its ray lands in the ideal image (the
// inverse model), supersampled 3x3.
cv::Mat render_distorted_grid(const Calibration& c, cv::Size size, double spacing, double offset,
                              bool grid = true) {
    cv::Mat img(size, CV_8UC1);
    for (int v = 0; v < size.height; ++v)
        for (int u = 0; u < size.width; ++u) {
            double ink = 0;
            for (int sy = 0; sy < 3; ++sy)
                for (int sx = 0; sx < 3; ++sx) {
                    const cv::Point2d p = c.undistort_pixel({u + (sx - 1.0) / 3, v + (sy - 1.0) / 3}, 12);
                    const double dx = std::abs(std::remainder(p.x - offset, spacing));
                    const double dy = std::abs(std::remainder(p.y - offset, spacing));
                    if (dx < 1.0 || (grid && dy < 1.0)) ink += 1.0 / 9;  // lines 2 px wide
                }
            img.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::lround(230 - 200 * ink));
        }
    return img;
}

// For the vertical line near x0: per row, the ink centroid in a window; then the RMS distance of those
// points from their best straight line x = a + b y (the line's residual curvature, pixels).
double vertical_line_residual(const cv::Mat& img, double x0, int y_from, int y_to, int half_window) {
    std::vector<double> ys, xs;
    double guess = x0;
    for (int y = y_from; y <= y_to; ++y) {
        double sw = 0, sx = 0;
        const int lo = static_cast<int>(std::lround(guess)) - half_window;
        for (int x = lo; x <= lo + 2 * half_window; ++x) {
            if (x < 0 || x >= img.cols) continue;
            const double w = std::max(0.0, 230.0 - img.at<std::uint8_t>(y, x));
            sw += w;
            sx += w * x;
        }
        if (sw <= 0) continue;
        guess = sx / sw;
        ys.push_back(y);
        xs.push_back(guess);
    }
    const double n = static_cast<double>(ys.size());
    double my = 0, mx = 0;
    for (std::size_t i = 0; i < ys.size(); ++i) my += ys[i] / n, mx += xs[i] / n;
    double syy = 0, sxy = 0;
    for (std::size_t i = 0; i < ys.size(); ++i)
        syy += (ys[i] - my) * (ys[i] - my), sxy += (ys[i] - my) * (xs[i] - mx);
    const double b = sxy / syy, a = mx - b * my;
    double ss = 0;
    for (std::size_t i = 0; i < ys.size(); ++i) ss += std::pow(xs[i] - (a + b * ys[i]), 2);
    return std::sqrt(ss / n);
}

}  // namespace

TEST(Calibration, InverseUndoesTheForwardModel) {
    const Calibration c = test_camera();
    double worst = 0;
    for (int v = 0; v < 480; v += 16)
        for (int u = 0; u < 640; u += 16) {
            const cv::Point2d d = c.distort_pixel({double(u), double(v)});
            const cv::Point2d back = c.undistort_pixel(d);
            worst = std::max(worst, std::hypot(back.x - u, back.y - v));
        }
    EXPECT_LT(worst, 1e-6);
    // The principal point does not move, and barrel distortion (k1 < 0) pulls the corners in.
    const cv::Point2d centre = c.distort_pixel({c.cc[0], c.cc[1]});
    EXPECT_NEAR(centre.x, c.cc[0], 1e-9);
    EXPECT_NEAR(centre.y, c.cc[1], 1e-9);
    const cv::Point2d corner = c.distort_pixel({0, 0});
    EXPECT_GT(corner.x, 5.0);
    EXPECT_GT(corner.y, 5.0);
}

TEST(Calibration, UndistortionStraightensAGrid) {
    const Calibration c = test_camera();
    const cv::Size size(640, 480);
    const double spacing = 80, offset = 0.5 + 40;
    // Vertical lines only, so no crossing line falls into the centroid windows.
    const cv::Mat distorted = render_distorted_grid(c, size, spacing, offset, false);
    const board::Undistorter u(c, size);
    cv::Mat straight;
    u.apply(distorted, straight);
    // A vertical line 200 px left of the centre, over most of the height.
    const double x_ideal = offset + 2 * spacing;  // 200.5 in the ideal image
    const double before = vertical_line_residual(distorted, c.distort_pixel({x_ideal, 60}).x, 60, 420, 6);
    const double after = vertical_line_residual(straight, x_ideal, 60, 420, 6);
    std::printf("line residual: distorted %.3f px, undistorted %.3f px\n", before, after);
    EXPECT_GT(before, 1.0);  // clearly curved in the real image
    EXPECT_LT(after, 0.1);   // straight after compensation (rendering and 1/32 px remap limit it)
    EXPECT_LT(after, before / 10);
    // And where the ideal camera puts it.
    const double x_at_centre = vertical_line_residual(straight, x_ideal, 230, 250, 6);
    EXPECT_LT(x_at_centre, 0.08);
}

TEST(Calibration, BoardInlineBouguetAndOpenCvFile) {
    board::BoardConfig b;
    b.set("camera.backend", "sim");
    b.set("camera.width", "720");
    b.set("camera.height", "576");
    b.set("calibration.fc", "[1018.874, 1120.137]");
    b.set("calibration.cc", "[336.226, 248.765]");
    b.set("calibration.kc", "[-0.3681, 1.5805, -0.0003, -0.0031]");
    b.set("calibration.convention", "bouguet");
    Calibration c = board::calibration_from_board(b);
    EXPECT_DOUBLE_EQ(c.cc[0], 335.226);  // Matlab's 1-based principal point, moved to 0-based
    EXPECT_DOUBLE_EQ(c.cc[1], 247.765);
    EXPECT_DOUBLE_EQ(c.kc[1], 1.5805);
    EXPECT_DOUBLE_EQ(c.kc[4], 0.0);
    EXPECT_EQ(c.image_size, cv::Size(720, 576));

    const auto dir = std::filesystem::temp_directory_path() / ("fcb_cal_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "cam.yaml")
        << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
           "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 520., 0.52, 318.5, 0., 510., 242.25, 0., 0., 1. ]\n"
           "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
           "   data: [ -0.28, 0.09, 0.0012, -0.0008, 0. ]\n";
    const Calibration f = board::import_opencv_calibration(dir / "cam.yaml");
    const Calibration t = test_camera();
    EXPECT_EQ(f.image_size, t.image_size);
    EXPECT_DOUBLE_EQ(f.fc[0], t.fc[0]);
    EXPECT_DOUBLE_EQ(f.alpha_c, 0.001);
    EXPECT_EQ(f.kc, t.kc);
    std::ofstream(dir / "rational.yaml")
        << "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 5., 0., 3., 0., 5., 2., 0., 0., 1. ]\n"
           "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 8\n   dt: d\n"
           "   data: [ 0., 0., 0., 0., 0., 0.5, 0., 0. ]\n";
    EXPECT_THROW(board::import_opencv_calibration(dir / "rational.yaml"), board::BoardError);
    EXPECT_THROW(board::import_opencv_calibration(dir / "none.yaml"), board::BoardError);
    std::filesystem::remove_all(dir);
}

TEST(Calibration, ScaledToAnotherSizeAndAspectChecked) {
    const Calibration c = test_camera();
    const Calibration h = c.scaled_to({320, 240});
    EXPECT_DOUBLE_EQ(h.fc[0], 260);
    EXPECT_DOUBLE_EQ(h.cc[0], (318.5 + 0.5) / 2 - 0.5);
    // The same physical ray: a half-size pixel distorts to half the full-size position (in continuous
    // coords).
    const cv::Point2d full = c.distort_pixel({100.5, 80.5});
    const cv::Point2d half = h.distort_pixel({(100.5 + 0.5) / 2 - 0.5, (80.5 + 0.5) / 2 - 0.5});
    EXPECT_NEAR((half.x + 0.5) * 2 - 0.5, full.x, 1e-9);
    EXPECT_THROW(board::Undistorter(c, {640, 360}), std::invalid_argument);
}

TEST(Calibration, UndistortingCameraFromTheBoard) {
    class Grid final : public hal::FrameGenerator {
      public:
        explicit Grid(cv::Mat img) : img_(std::move(img)) {}
        void configure(cv::Size) override {}
        bool generate(std::uint64_t i, cv::Mat& luma) override {
            img_.copyTo(luma);
            return i < 2;
        }
        cv::Mat img_;
    };
    // Frames of half the calibration size: the board's calibration is scaled to them.
    const Calibration c = test_camera().scaled_to({320, 240});
    const cv::Mat distorted = render_distorted_grid(c, {320, 240}, 40, 20.5);
    board::BoardConfig b;
    for (const auto& [k, v] :
         std::vector<std::pair<std::string, std::string>>{{"camera.backend", "sim"},
                                                          {"camera.sim.source", "synthetic"},
                                                          {"camera.width", "320"},
                                                          {"camera.height", "240"},
                                                          {"calibration.width", "640"},
                                                          {"calibration.height", "480"},
                                                          {"camera.fps", "30"},
                                                          {"gpio.backend", "sim"},
                                                          {"model.path", "/m"},
                                                          {"calibration.enabled", "true"},
                                                          {"calibration.fc", "520, 510"},
                                                          {"calibration.cc", "318.5, 242.25"},
                                                          {"calibration.alpha_c", "0.001"},
                                                          {"calibration.kc", "-0.28, 0.09, 0.0012, -0.0008"}})
        b.set(k, v);
    b.validate();
    hal::VirtualClock clock;
    auto cam = board::make_camera(b, clock, std::make_shared<Grid>(distorted));
    cam->start();
    hal::Frame f;
    ASSERT_EQ(cam->next(f, -1), hal::CaptureStatus::ok) << cam->last_error();
    cv::Mat expect;
    board::Undistorter(test_camera(), {320, 240}).apply(distorted, expect);
    EXPECT_EQ(cv::norm(f.luma, expect, cv::NORM_INF), 0.0);
    EXPECT_NE(cv::norm(f.luma, distorted, cv::NORM_INF), 0.0);
}
