// Tests of the skin-texture virtual markers: criteria on synthetic textures with known sub-pixel shifts,
// border loss, invariances, the profile model on edges, the error measure, and NCC tracking on Talking Face
// frames.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/markers.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using Eigen::Vector2d;

namespace {

#ifndef FACECAP_MARKERS_DATA_TESTS  // synthetic tests (label unit;qemu)

// A smooth aperiodic-looking texture: a sum of 24 plane waves (wavelengths 5..23 px, random directions and
// phases from a fixed-seed LCG), evaluated analytically so a shifted copy has no interpolation error.
class Texture {
  public:
    explicit Texture(std::uint32_t seed) {
        std::uint32_t s = seed;
        auto uniform = [&s] {
            s = s * 1664525u + 1013904223u;
            return static_cast<double>(s >> 8) / static_cast<double>(1u << 24);
        };
        for (int k = 0; k < 24; ++k) {
            const double wavelength = 5 + 18 * uniform();
            const double angle = 2 * M_PI * uniform();
            waves_.push_back({2 * M_PI / wavelength * std::cos(angle),
                              2 * M_PI / wavelength * std::sin(angle), 2 * M_PI * uniform(),
                              6 + 6 * uniform()});
        }
    }
    double operator()(double x, double y) const {
        double v = 0;
        for (const auto& w : waves_) v += w.amp * std::sin(w.kx * x + w.ky * y + w.phase);
        return v;
    }
    // The texture moved by (dx, dy): pixel (x, y) shows texture point (x - dx, y - dy). out = offset + gain *
    // t.
    cv::Mat render(int w, int h, double dx, double dy, double gain = 1, double offset = 128) const {
        cv::Mat img(h, w, CV_8UC1);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                img.at<uchar>(y, x) = cv::saturate_cast<uchar>(offset + gain * (*this)(x - dx, y - dy));
        return img;
    }

  private:
    struct Wave {
        double kx, ky, phase, amp;
    };
    std::vector<Wave> waves_;
};

std::vector<Vector2d> grid_points() {
    std::vector<Vector2d> pts;
    for (int y = 40; y <= 120; y += 40)
        for (int x = 40; x <= 120; x += 40) pts.push_back({x + 0.0, y + 0.0});
    return pts;
}

struct ShiftCase {
    ft::MarkerCriterion criterion;
    double tolerance_px;  // max error over the 9 markers; measured (see docs/markers.md) with a margin
};

class SubpixelShift : public ::testing::TestWithParam<ShiftCase> {};

TEST_P(SubpixelShift, RecoversAKnownSubpixelShift) {
    const Texture tex(12345);
    ft::MarkerOptions opt;
    opt.criterion = GetParam().criterion;
    const std::vector<Vector2d> pts = grid_points();
    const std::vector<Vector2d> shifts = {{2.3, -1.6}, {-0.4, 3.7}, {-4.2, -2.5}};
    for (const Vector2d& shift : shifts) {
        ft::MarkerTracker tracker(opt);
        tracker.init(tex.render(160, 160, 0, 0), pts);
        const auto st = tracker.track(tex.render(160, 160, shift.x(), shift.y()));
        ASSERT_EQ(st.size(), pts.size());
        double worst = 0;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            EXPECT_FALSE(st[i].lost);
            worst = std::max(worst, (st[i].position - (pts[i] + shift)).norm());
            EXPECT_GT(st[i].confidence, 0.0);
        }
        EXPECT_LT(worst, GetParam().tolerance_px)
            << ft::criterion_name(opt.criterion) << " shift " << shift.transpose();
    }
}

INSTANTIATE_TEST_SUITE_P(Criteria, SubpixelShift,
                         ::testing::Values(ShiftCase{ft::MarkerCriterion::Ncc, 0.15},
                                           ShiftCase{ft::MarkerCriterion::MutualInfo, 0.5},
                                           ShiftCase{ft::MarkerCriterion::N4L1, 0.2},
                                           ShiftCase{ft::MarkerCriterion::Profile, 0.3}),
                         [](const auto& param_info) {
                             return std::string(ft::criterion_name(param_info.param.criterion));
                         });

TEST(Markers, WithoutSubpixelTheShiftIsRoundedToWholePixels) {
    const Texture tex(12345);
    ft::MarkerOptions opt;
    opt.subpixel = false;
    ft::MarkerTracker tracker(opt);
    tracker.init(tex.render(160, 160, 0, 0), grid_points());
    const auto st = tracker.track(tex.render(160, 160, 2.3, -1.6));
    for (std::size_t i = 0; i < st.size(); ++i)
        EXPECT_EQ(st[i].displacement, Vector2d(2, -2)) << "marker " << i;
}

TEST(Markers, PointsNearTheBorderAreLost) {
    const Texture tex(7);
    ft::MarkerOptions opt;
    ft::MarkerTracker tracker(opt);
    const int m = tracker.margin();  // 25/2 + 1 with the thesis sizes
    EXPECT_EQ(m, 13);
    // One marker inside, one too close to the left border, one outside the image, one NaN.
    const std::vector<Vector2d> pts = {{80, 80}, {m - 2.0, 80}, {-5, 80}, {NAN, 3}};
    tracker.init(tex.render(160, 160, 0, 0), pts);
    EXPECT_FALSE(tracker.status()[0].lost);
    EXPECT_TRUE(tracker.status()[1].lost);
    EXPECT_TRUE(tracker.status()[2].lost);
    EXPECT_TRUE(tracker.status()[3].lost);

    // A marker that walks to the right border gets lost there and then stays where it was.
    ft::MarkerTracker walker(opt);
    const double start = 160 - m - 6.0;
    walker.init(tex.render(160, 160, 0, 0), {{start, 80}});
    bool lost = false;
    Vector2d last{0, 0};
    for (int k = 1; k <= 6 && !lost; ++k) {
        const auto st = walker.track(tex.render(160, 160, 3.0 * k, 0));
        lost = st[0].lost;
        if (!lost) {
            EXPECT_NEAR(st[0].position.x(), start + 3.0 * k, 0.15);
            last = st[0].position;
        } else {
            EXPECT_EQ(st[0].position, last);
            EXPECT_EQ(st[0].confidence, 0.0);
            // At the lost frame the marker really was within the margin of the border.
            EXPECT_GT(std::floor(last.x()) + m, 160 - 1);
        }
    }
    EXPECT_TRUE(lost);
    const auto again = walker.track(tex.render(160, 160, 0, 0));
    EXPECT_TRUE(again[0].lost);
    EXPECT_EQ(again[0].position, last);
}

TEST(Markers, NccIsInvariantToGainAndOffset) {
    const Texture tex(99);
    cv::Mat a, b;
    tex.render(15, 15, 0, 0).convertTo(a, CV_32F);
    b = 0.45 * a + 37.0;
    EXPECT_NEAR(ft::ncc(a, b), 1.0, 1e-9);
    EXPECT_NEAR(ft::ncc(a, -2.0 * a + 300.0), -1.0, 1e-9);
    EXPECT_EQ(ft::ncc(a, cv::Mat(15, 15, CV_32F, cv::Scalar(5))), 0.0);  // flat: no defined correlation

    // Tracking: the same shift under a darker, offset frame gives the same answer as without the change.
    ft::MarkerOptions opt;
    ft::MarkerTracker plain(opt), changed(opt);
    plain.init(tex.render(160, 160, 0, 0), grid_points());
    changed.init(tex.render(160, 160, 0, 0), grid_points());
    const auto p = plain.track(tex.render(160, 160, 1.7, 2.2));
    const auto c = changed.track(tex.render(160, 160, 1.7, 2.2, 0.5, 90));
    for (std::size_t i = 0; i < p.size(); ++i) {
        EXPECT_LT((c[i].position - p[i].position).norm(), 0.05) << "marker " << i;
        EXPECT_LT((c[i].position - (grid_points()[i] + Vector2d(1.7, 2.2))).norm(), 0.15);
    }
}

// The texture with a slowly varying contrast envelope (like skin next to smoother skin), at low contrast.
cv::Mat render_modulated(const Texture& tex, double dx, double dy) {
    cv::Mat img(160, 160, CV_8UC1);
    for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) {
            const double u = x - dx, v = y - dy;
            const double envelope = 1 + 0.6 * std::sin(2 * M_PI * u / 29) * std::sin(2 * M_PI * v / 31);
            img.at<uchar>(y, x) = cv::saturate_cast<uchar>(128 + 0.2 * envelope * tex(u, v));
        }
    return img;
}

// A monotone (non-decreasing, saturating) grey-level remap: a strong non-linear contrast stretch about 128.
uchar remap_grey(uchar g) {
    const double u = g - 128.0;
    return cv::saturate_cast<uchar>(128 + 3 * u + u * u * u / 150);
}
cv::Mat remap_monotone(const cv::Mat& img) {
    cv::Mat out(img.size(), CV_8UC1);
    for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) out.at<uchar>(y, x) = remap_grey(img.at<uchar>(y, x));
    return out;
}

TEST(Markers, MutualInformationMatchesUnderAMonotoneRemapWhereL1DoesNot) {
    const Texture tex(4242);
    const cv::Mat frame0 = render_modulated(tex, 0, 0);
    const Vector2d shift(2.0, -3.0);
    const cv::Mat frame1 = remap_monotone(render_modulated(tex, shift.x(), shift.y()));
    const std::vector<Vector2d> pts = grid_points();

    auto errors = [&](ft::MarkerCriterion c) {
        ft::MarkerOptions opt;
        opt.criterion = c;
        ft::MarkerTracker t(opt);
        t.init(frame0, pts);
        const auto st = t.track(frame1);
        std::vector<double> e;
        for (std::size_t i = 0; i < pts.size(); ++i) e.push_back((st[i].position - (pts[i] + shift)).norm());
        return e;
    };
    const auto mi = errors(ft::MarkerCriterion::MutualInfo);
    const auto l1 = errors(ft::MarkerCriterion::N4L1);
    int mi_ok = 0, l1_ok = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        mi_ok += mi[i] < 0.25;
        l1_ok += l1[i] < 1.0;
    }
    // Measured: MI within 0.03 px at all 9 markers; N4 + L1 more than 6 px off at 5 of them.
    EXPECT_EQ(mi_ok, 9) << "MI should find every marker under a monotone remap";
    EXPECT_LE(l1_ok, 6) << "N4 + L1 compares grey-level differences, which the contrast stretch changes";

    // The rank binning makes MI exactly invariant to a strictly increasing remap of a patch (this patch's
    // grey levels stay inside the range where remap_grey does not saturate).
    const cv::Mat a8 = frame0(cv::Rect(60, 60, 15, 15)).clone();
    cv::Mat a, b;
    a8.convertTo(a, CV_32F);
    remap_monotone(a8).convertTo(b, CV_32F);
    double lo, hi;
    cv::minMaxLoc(b, &lo, &hi);
    ASSERT_GT(lo, 0);
    ASSERT_LT(hi, 255);
    EXPECT_DOUBLE_EQ(ft::mutual_information(a, b, 8), ft::mutual_information(a, a, 8));
    EXPECT_LT(ft::ncc(a, b), 0.999);  // ... which NCC is not: the remap is not affine
}

// A vertical blurred step at x = edge: grey = low + (high - low) * sigmoid((x - edge) / width).
cv::Mat edge_image(double strong_edge, double weak_edge) {
    cv::Mat img(120, 120, CV_8UC1);
    for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) {
            const double s = 1 / (1 + std::exp(-(x - strong_edge) / 0.8));
            const double w = 1 / (1 + std::exp(-(x - weak_edge) / 0.8));
            img.at<uchar>(y, x) = cv::saturate_cast<uchar>(60 + 110 * s + 35 * w);
        }
    return img;
}

TEST(Markers, StrongestEdgeAlongAProfile) {
    const cv::Mat img = edge_image(50.3, 56.0);
    const auto t = ft::strongest_edge(img, {48, 60}, {1, 0}, 7);
    ASSERT_TRUE(t.has_value());
    EXPECT_NEAR(48 + *t, 50.3, 0.1);
    // Along a direction parallel to the edge there is no edge at all.
    EXPECT_FALSE(ft::strongest_edge(img, {48, 60}, {0, 1}, 7).has_value());
    // A line leaving the image gives no answer.
    EXPECT_FALSE(ft::strongest_edge(img, {3, 60}, {1, 0}, 7).has_value());
}

TEST(Markers, ProfileModelFollowsTheStrongEdgeNotTheWeakOne) {
    ft::MarkerOptions opt;
    opt.criterion = ft::MarkerCriterion::Profile;
    ft::MarkerTracker tracker(opt);
    tracker.init(edge_image(50.0, 56.0), {{50.0, 60.0}});
    // Both edges move right by 3.4 px; the weak one then sits 2.6 px from the old position, the strong
    // one 3.4.
    const cv::Mat moved = edge_image(53.4, 59.4);
    const auto st = tracker.track(moved);
    EXPECT_FALSE(st[0].lost);
    EXPECT_NEAR(st[0].position.x(), 53.4, 0.25);
    // ... which is where thesis 2.4.2's strongest-edge rule puts it too.
    const auto t = ft::strongest_edge(moved, {50.0, 60.0}, {1, 0}, 7);
    ASSERT_TRUE(t.has_value());
    EXPECT_NEAR(st[0].position.x(), 50.0 + *t, 0.25);
    // Along the edge nothing constrains the position: ties keep the smallest displacement.
    EXPECT_EQ(st[0].position.y(), 60.0);
}

TEST(Markers, AnUpdatedTemplateAccumulatesStepErrorsAFixedOneDoesNot) {
    const Texture tex(5);
    ft::MarkerOptions fixed_opt, every_opt;
    every_opt.update = ft::TemplateUpdate::EveryFrame;
    fixed_opt.update = ft::TemplateUpdate::Fixed;
    ft::MarkerTracker fixed(fixed_opt), every(every_opt);
    fixed.init(tex.render(160, 160, 0, 0), grid_points());
    every.init(tex.render(160, 160, 0, 0), grid_points());
    // A slow constant motion of (0.6, -0.35) px per frame over 10 frames.
    double fixed_sum = 0, every_sum = 0;
    for (int k = 1; k <= 10; ++k) {
        const cv::Mat f = tex.render(160, 160, 0.6 * k, -0.35 * k);
        fixed.track(f);
        every.track(f);
    }
    for (std::size_t i = 0; i < grid_points().size(); ++i) {
        const Vector2d truth = grid_points()[i] + Vector2d(6.0, -3.5);
        const double ef = (fixed.points()[i] - truth).norm(), ee = (every.points()[i] - truth).norm();
        std::printf("marker %zu fixed %.3f every-frame %.3f\n", i, ef, ee);
        EXPECT_LT(ef, 0.15) << "fixed template, marker " << i;
        // Ten steps, each within the single-shift tolerance: bounded, but (see below) larger.
        EXPECT_LT(ee, 10 * 0.15) << "updated template, marker " << i;
        fixed_sum += ef;
        every_sum += ee;
    }
    // The re-sampled template carries each step's sub-pixel bias into the next: the error grows with the
    // number of frames, which the fixed template cannot do.
    EXPECT_GT(every_sum, 3 * fixed_sum);
}

TEST(Markers, BadOptionsAndFramesAreRefused) {
    ft::MarkerOptions o;
    o.patch_size = 14;
    EXPECT_THROW(ft::MarkerTracker{o}, std::invalid_argument);
    o = {};
    o.search_size = 15;
    EXPECT_THROW(ft::MarkerTracker{o}, std::invalid_argument);
    o = {};
    o.mi_bins = 1;
    EXPECT_THROW(ft::MarkerTracker{o}, std::invalid_argument);
    o = {};
    o.profile_shrinkage = 0;
    EXPECT_THROW(ft::MarkerTracker{o}, std::invalid_argument);

    ft::MarkerTracker t(ft::MarkerOptions{});
    EXPECT_THROW(t.init(cv::Mat(), {}), std::invalid_argument);
    EXPECT_THROW(t.init(cv::Mat(50, 50, CV_8UC3), {}), std::invalid_argument);
    t.init(cv::Mat(50, 50, CV_8UC1, cv::Scalar(0)), {{25, 25}});
    EXPECT_THROW(t.track(cv::Mat(40, 50, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
    // A flat frame: nothing to match, the marker stays put with zero confidence.
    const auto st = t.track(cv::Mat(50, 50, CV_8UC1, cv::Scalar(0)));
    EXPECT_EQ(st[0].position, Vector2d(25, 25));
    EXPECT_EQ(st[0].confidence, 0.0);
}

TEST(Markers, CriterionNamesRoundTrip) {
    for (auto c : {ft::MarkerCriterion::Ncc, ft::MarkerCriterion::MutualInfo, ft::MarkerCriterion::N4L1,
                   ft::MarkerCriterion::Profile})
        EXPECT_EQ(ft::parse_criterion(ft::criterion_name(c)), c);
    EXPECT_FALSE(ft::parse_criterion("sad").has_value());
}

TEST(Markers, N4FilterAndDerivativeProfile) {
    cv::Mat img(3, 3, CV_32F, cv::Scalar(10));
    img.at<float>(1, 1) = 20;
    img.at<float>(0, 1) = 14;
    const cv::Mat f = ft::n4_filter(img);
    ASSERT_EQ(f.size(), cv::Size(1, 1));
    EXPECT_FLOAT_EQ(f.at<float>(0, 0), 4 * 20 - 14 - 10 - 10 - 10);

    Eigen::VectorXd g(4);
    g << 10, 30, 30, 20;  // dg = 20, 0, -10; sum |dg| = 30; + (n - 1) = 3
    const Eigen::VectorXd y = ft::normalized_derivative_profile(g);
    EXPECT_NEAR(y(0), 20.0 / 33, 1e-12);
    EXPECT_NEAR(y(1), 0.0, 1e-12);
    EXPECT_NEAR(y(2), -10.0 / 33, 1e-12);
    // Offset-invariant exactly; scale-invariant up to the (n - 1) term.
    EXPECT_EQ(ft::normalized_derivative_profile((g.array() + 50).matrix()), y);
}

TEST(Markers, ErrorMeasureAndPointSubsets) {
    ft::Landmarks truth;
    truth.points.assign(68, Vector2d(0, 0));
    truth.points[27] = {100, 100};
    truth.points[32] = {260, 100};  // inter-ocular 160 px
    truth.points[29] = {140, 102};
    const std::vector<int> idx = {27, 29};
    const auto e = ft::marker_error({{100, 108}, {140, 102}}, truth, idx);
    EXPECT_DOUBLE_EQ(e.interocular_px, 160);
    EXPECT_DOUBLE_EQ(e.error, 8.0 / 160 / 2);
    EXPECT_DOUBLE_EQ(e.max_error, 8.0 / 160);
    EXPECT_THROW(ft::marker_error({{0, 0}}, truth, idx), std::invalid_argument);
    EXPECT_THROW(ft::marker_error({{0, 0}}, truth, {68}), std::invalid_argument);

    EXPECT_EQ(ft::parse_point_subset("all", ft::Markup::Fgnet68).size(), 68u);
    EXPECT_EQ(ft::parse_point_subset("eye-corners", ft::Markup::Fgnet68), (std::vector<int>{27, 29, 32, 34}));
    EXPECT_EQ(ft::parse_point_subset("scored", ft::Markup::Fgnet68).size(), 15u);
    EXPECT_EQ(ft::parse_point_subset("3,7,67", ft::Markup::Fgnet68), (std::vector<int>{3, 7, 67}));
    EXPECT_THROW(ft::parse_point_subset("3,x", ft::Markup::Fgnet68), std::invalid_argument);
    EXPECT_THROW(ft::parse_point_subset("68", ft::Markup::Fgnet68), std::invalid_argument);
    EXPECT_THROW(ft::parse_point_subset("4,4", ft::Markup::Fgnet68), std::invalid_argument);
    EXPECT_THROW(ft::parse_point_subset("", ft::Markup::Fgnet68), std::invalid_argument);
}

#else  // FACECAP_MARKERS_DATA_TESTS: Talking Face tests (label data)

// Measured (Debug and Release, x86-64): worst per-frame mean 0.0164, worst single corner 0.0341; the bounds
// are those times 1.5. Leaving the markers at their frame-0 positions gives a worst mean of 0.122 over these
// frames.
constexpr double kMeanBound = 0.025;
constexpr double kPointBound = 0.05;

// Real data: NCC (default options) started on the ground truth of frame 0 tracks the four eye corners through
// frames 0-49. Bound: measured worst normalised error over the 4 corners and 50 frames (docs/markers.md) plus
// a margin.
TEST(MarkersData, NccEyeCornersStayNearTheGroundTruthOnTalkingFace) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const auto dir = facecap::test::data_dir() / "talking_face";
    auto stem = [](int k) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "franck_%05d", k);
        return std::string(buf);
    };
    const std::vector<int> corners = ft::parse_point_subset("eye-corners", ft::Markup::Fgnet68);
    const ft::Landmarks gt0 = ft::read_pts(dir / "points" / (stem(0) + ".pts"));
    std::vector<Vector2d> start;
    for (int i : corners) start.push_back(gt0.points[static_cast<std::size_t>(i)]);
    ft::MarkerTracker tracker(ft::MarkerOptions{});
    tracker.init(facecap::hal::read_luma(dir / "images" / (stem(0) + ".jpg")), start);
    double worst_mean = 0, worst_point = 0, worst_static = 0;
    for (int k = 1; k < 50; ++k) {
        const auto st = tracker.track(facecap::hal::read_luma(dir / "images" / (stem(k) + ".jpg")));
        for (const auto& s : st) EXPECT_FALSE(s.lost) << "frame " << k;
        const ft::Landmarks gt = ft::read_pts(dir / "points" / (stem(k) + ".pts"));
        const auto e = ft::marker_error(tracker.points(), gt, corners);
        worst_mean = std::max(worst_mean, e.error);
        worst_point = std::max(worst_point, e.max_error);
        worst_static = std::max(worst_static, ft::marker_error(start, gt, corners).error);
    }
    RecordProperty("worst_mean_error", std::to_string(worst_mean));
    RecordProperty("worst_point_error", std::to_string(worst_point));
    std::printf("eye corners, frames 1-49: worst mean %.5f, worst corner %.5f, not moving %.5f\n", worst_mean,
                worst_point, worst_static);
    EXPECT_LT(worst_mean, kMeanBound);
    EXPECT_LT(worst_point, kPointBound);
    // The tracking does real work: the head moves enough that standing still is several times worse.
    EXPECT_GT(worst_static, 4 * worst_mean);
}

#endif

}  // namespace
