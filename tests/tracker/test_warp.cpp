// Warp kernels: exactness on identity and linear images, fixed vs float bound, clamping, kernels, bad input.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/internal/span_warp.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "facecap/tracker/warp.hpp"
#include "test_data.hpp"
#include "warp_test_support.hpp"

namespace ft = facecap::tracker;
namespace wt = facecap::warptest;
using facecap::test::data_dir;

namespace {

class Warp : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        if (!std::filesystem::exists(data_dir() / "candide3/candide3.wfm")) return;
        model_ = new ft::CandideModel(ft::CandideModel::load(data_dir() / "candide3/candide3.wfm"));
        face_ = new ft::NormalizedFace(ft::NormalizedFace::frontal(*model_));
        lut_ = new ft::BaryLut(ft::BaryLut::build(*face_));
    }
    static void TearDownTestSuite() {
        delete lut_;
        delete face_;
        delete model_;
        lut_ = nullptr;
        face_ = nullptr;
        model_ = nullptr;
    }
    void SetUp() override { FACECAP_REQUIRE_DATA("candide3/candide3.wfm"); }

    // Source vertices = A * destination + b.
    static Eigen::Matrix2Xd affine(const Eigen::Matrix2d& a, const Eigen::Vector2d& b) {
        Eigen::Matrix2Xd s = a * face_->vertices();
        s.colwise() += b;
        return s;
    }
    // A random pose on a 720 x 576 frame with small AU-like jitter on every vertex.
    static Eigen::Matrix2Xd random_pose(wt::Lcg& rng, double jitter_px = 1.5) {
        ft::ShapedModel shaped(*model_, std::vector<double>{}, ft::AuSelection::thesis_six(*model_));
        ft::FaceParams p;
        p.pose = {rng.uniform(-15, 15),  rng.uniform(-20, 20),  rng.uniform(-25, 25),
                  rng.uniform(120, 240), rng.uniform(280, 440), rng.uniform(220, 360)};
        for (int k = 0; k < 6; ++k) p.alpha.push_back(rng.uniform(-0.3, 0.3));
        Eigen::Matrix2Xd v = shaped.project(p);
        for (Eigen::Index i = 0; i < v.size(); ++i) v.data()[i] += rng.uniform(-jitter_px, jitter_px);
        return v;
    }

    static ft::CandideModel* model_;
    static ft::NormalizedFace* face_;
    static ft::BaryLut* lut_;
};
ft::CandideModel* Warp::model_ = nullptr;
ft::NormalizedFace* Warp::face_ = nullptr;
ft::BaryLut* Warp::lut_ = nullptr;

std::vector<ft::WarpKernel> kernels() {
    std::vector<ft::WarpKernel> k{ft::WarpKernel::Scalar};
    if (ft::warp_kernel_available(ft::WarpKernel::Neon)) k.push_back(ft::WarpKernel::Neon);
    return k;
}

}  // namespace

TEST_F(Warp, IdentityMeshReturnsThePixelsExactly) {
    // Source mesh = destination mesh shifted by whole pixels: every sample lands on a pixel centre.
    const cv::Mat frame = wt::noise_image(100, 90, 7);
    const Eigen::Matrix2Xd src = affine(Eigen::Matrix2d::Identity(), Eigen::Vector2d(13, 9));
    const int n = lut_->pixel_count();
    std::vector<float> fb(static_cast<std::size_t>(n)), fn(static_cast<std::size_t>(n));
    ASSERT_TRUE(ft::warp_float_bilinear(frame, src, *lut_, fb.data()).ok());
    ASSERT_TRUE(ft::warp_float_nearest(frame, src, *lut_, fn.data()).ok());
    for (ft::WarpKernel k : kernels()) {
        std::vector<std::int16_t> fx(static_cast<std::size_t>(n));
        const auto r = ft::warp_fixed(frame, ft::vertices_to_q16(src), *lut_, fx.data(), nullptr, k);
        ASSERT_TRUE(r.ok());
        EXPECT_EQ(r.out_of_frame, 0);
        for (int i = 0; i < n; ++i) {
            const auto xy = lut_->pixel_xy()[static_cast<std::size_t>(i)];
            const int expect = frame.at<std::uint8_t>(xy[1] + 9, xy[0] + 13);
            ASSERT_NEAR(fb[static_cast<std::size_t>(i)], expect, 1e-4) << i;
            ASSERT_EQ(fn[static_cast<std::size_t>(i)], expect) << i;
            ASSERT_EQ(fx[static_cast<std::size_t>(i)], expect * ft::kSampleScale)
                << i << " " << ft::to_string(k);
        }
    }
}

TEST_F(Warp, LinearImageGivesTheMappedCoordinate) {
    // f(x, y) = x + y is reproduced exactly by bilinear interpolation, so the warped value is X + Y of the
    // source coordinate, computed here independently as A p + b.
    cv::Mat frame(128, 128, CV_8UC1);
    for (int y = 0; y < 128; ++y)
        for (int x = 0; x < 128; ++x) frame.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(x + y);
    wt::Lcg rng(11);
    double worst_float = 0, worst_fixed = 0, worst_nearest = 0;
    for (int trial = 0; trial < 50; ++trial) {
        const double ang = rng.uniform(-0.6, 0.6), s = rng.uniform(0.6, 1.5);
        Eigen::Matrix2d a;
        a << s * std::cos(ang), -s * std::sin(ang), s * std::sin(ang) * rng.uniform(0.8, 1.2),
            s * std::cos(ang);
        const Eigen::Vector2d b(rng.uniform(20, 40), rng.uniform(20, 40));
        const Eigen::Matrix2Xd src = affine(a, b);
        const int n = lut_->pixel_count();
        std::vector<float> fb(static_cast<std::size_t>(n)), fn(static_cast<std::size_t>(n));
        std::vector<std::uint8_t> valid(static_cast<std::size_t>(n));
        ASSERT_TRUE(ft::warp_float_bilinear(frame, src, *lut_, fb.data(), valid.data()).ok());
        ASSERT_TRUE(ft::warp_float_nearest(frame, src, *lut_, fn.data()).ok());
        std::vector<std::int16_t> fx(static_cast<std::size_t>(n));
        ASSERT_TRUE(ft::warp_fixed(frame, ft::vertices_to_q16(src), *lut_, fx.data()).ok());
        for (int i = 0; i < n; ++i) {
            const auto xy = lut_->pixel_xy()[static_cast<std::size_t>(i)];
            const Eigen::Vector2d q = a * Eigen::Vector2d(xy[0], xy[1]) + b;
            if (q.x() < 0 || q.y() < 0 || q.x() > 127 || q.y() > 127) continue;
            worst_float = std::max(worst_float, std::abs(fb[static_cast<std::size_t>(i)] - (q.x() + q.y())));
            worst_fixed =
                std::max(worst_fixed, std::abs(fx[static_cast<std::size_t>(i)] / 16.0 - (q.x() + q.y())));
            worst_nearest =
                std::max(worst_nearest, std::abs(fn[static_cast<std::size_t>(i)] -
                                                 (std::floor(q.x() + 0.5) + std::floor(q.y() + 0.5))));
        }
    }
    EXPECT_LT(worst_float, 1e-4);
    // Output rounding 1/32, plus 2 * (2^-11 fraction truncation + stepping) per coordinate.
    EXPECT_LT(worst_fixed, 1.0 / 32 + 4.0 / 2048 + 1e-6);
    EXPECT_LT(worst_nearest, 1e-9);
    RecordProperty("linear_fixed_max_error", std::to_string(worst_fixed));
}

TEST_F(Warp, FixedPointIsWithinOneGreyLevelOfFloatBilinear) {
    // Noise frames (the steepest gradients there are) and, if present, a real Talking Face frame.
    std::vector<cv::Mat> frames{wt::noise_image(720, 576, 3)};
    cv::Mat smooth;
    cv::resize(wt::noise_image(90, 72, 4), smooth, cv::Size(720, 576), 0, 0, cv::INTER_CUBIC);
    frames.push_back(smooth);
    const auto jpg = data_dir() / "talking_face/images/franck_00000.jpg";
    if (std::filesystem::exists(jpg)) frames.push_back(facecap::hal::read_luma(jpg));
    wt::Lcg rng(5);
    double worst = 0, sum = 0;
    long count = 0;
    const int n = lut_->pixel_count();
    std::vector<float> ref(static_cast<std::size_t>(n));
    std::vector<std::int16_t> fx(static_cast<std::size_t>(n));
    std::vector<std::uint8_t> vref(static_cast<std::size_t>(n)), vfx(static_cast<std::size_t>(n));
    for (const cv::Mat& frame : frames)
        for (int trial = 0; trial < 30; ++trial) {
            const Eigen::Matrix2Xd src = random_pose(rng);
            const auto rr = ft::warp_float_bilinear(frame, src, *lut_, ref.data(), vref.data());
            ASSERT_TRUE(rr.ok());
            for (ft::WarpKernel k : kernels()) {
                const auto rf =
                    ft::warp_fixed(frame, ft::vertices_to_q16(src), *lut_, fx.data(), vfx.data(), k);
                ASSERT_TRUE(rf.ok());
                EXPECT_NEAR(rf.out_of_frame, rr.out_of_frame, 2);
                for (int i = 0; i < n; ++i) {
                    const double d =
                        std::abs(fx[static_cast<std::size_t>(i)] / 16.0 - ref[static_cast<std::size_t>(i)]);
                    worst = std::max(worst, d);
                    sum += d;
                    ++count;
                }
            }
        }
    EXPECT_LE(worst, 1.0);
    RecordProperty("fixed_vs_float_max", std::to_string(worst));
    RecordProperty("fixed_vs_float_mean", std::to_string(sum / static_cast<double>(count)));
    std::printf("fixed vs float bilinear: max %.4f mean %.5f grey levels over %ld samples\n", worst,
                sum / static_cast<double>(count), count);
}

TEST_F(Warp, NeonIsBitIdenticalToScalar) {
    if (!ft::warp_kernel_available(ft::WarpKernel::Neon)) {
        EXPECT_EQ(ft::best_warp_kernel(), ft::WarpKernel::Scalar);
        GTEST_SKIP() << "no NEON on this CPU";
    }
    EXPECT_EQ(ft::best_warp_kernel(), ft::WarpKernel::Neon);
    const cv::Mat frame = wt::noise_image(720, 576, 9);
    wt::Lcg rng(8);
    const int n = lut_->pixel_count();
    std::vector<std::int16_t> a(static_cast<std::size_t>(n)), b(static_cast<std::size_t>(n));
    std::vector<std::uint8_t> va(static_cast<std::size_t>(n)), vb(static_cast<std::size_t>(n));
    for (int trial = 0; trial < 40; ++trial) {
        Eigen::Matrix2Xd src = random_pose(rng);
        if (trial % 4 == 0) src.row(0).array() += 300;  // partly out of the frame
        const auto q = ft::vertices_to_q16(src);
        const auto ra = ft::warp_fixed(frame, q, *lut_, a.data(), va.data(), ft::WarpKernel::Scalar);
        const auto rb = ft::warp_fixed(frame, q, *lut_, b.data(), vb.data(), ft::WarpKernel::Neon);
        ASSERT_EQ(ra.out_of_frame, rb.out_of_frame);
        ASSERT_EQ(a, b);
        ASSERT_EQ(va, vb);
    }
}

// The tracker's warps of every ISA this CPU has (NEON under qemu-aarch64, SSE2 and AVX2 on x86-64): the span
// warp (with its in-frame plan) and the triangle warp give warp_fixed's samples, in their order, and its
// out-of-frame count, on a noise frame inside, across and far outside the frame.
TEST_F(Warp, TrackerWarpsAreBitIdenticalToWarpFixed) {
    namespace fi = ft::internal;
    const cv::Mat frame = wt::noise_image(720, 576, 11);
    const fi::SpanWarpPlan plan = fi::SpanWarpPlan::build(*lut_);
    const fi::TrianglePlan tplan = fi::TrianglePlan::build(*lut_);
    const std::size_t n = static_cast<std::size_t>(lut_->pixel_count());
    std::vector<std::int16_t> ref(n), got(n + 1);
    wt::Lcg rng(12);
    int crossing = 0;
    for (int trial = 0; trial < 60; ++trial) {
        Eigen::Matrix2Xd src = random_pose(rng, trial % 2 ? 1.5 : 6.0);
        if (trial % 3 == 1) src.row(0).array() += rng.uniform(150, 450);  // partly out of the frame
        if (trial % 3 == 2) src.row(1).array() -= rng.uniform(150, 400);
        if (trial == 59) src.array() += 20000;  // clamped vertices, all outside
        const auto q = ft::vertices_to_q16(src);
        const auto r = ft::warp_fixed(frame, q, *lut_, ref.data(), nullptr, ft::WarpKernel::Scalar);
        crossing += r.out_of_frame > 0 && r.out_of_frame < lut_->pixel_count() ? 1 : 0;
        for (fi::Isa isa : fi::available_isas()) {
            for (bool triangles : {false, true}) {
                got[n] = 777;
                const auto w = triangles ? fi::warp_fixed_triangles(frame, q, *lut_, tplan, got.data(), isa)
                                         : fi::warp_fixed_spans(frame, q, *lut_, got.data(), isa, &plan);
                const char* what = triangles ? "triangle warp" : "span warp";
                ASSERT_TRUE(w.ok()) << what << " " << fi::to_string(isa);
                ASSERT_EQ(w.out_of_frame, r.out_of_frame) << what << " " << fi::to_string(isa) << " trial " << trial;
                for (std::size_t k = 0; k < n; ++k)
                    ASSERT_EQ(got[k], ref[triangles ? static_cast<std::size_t>(tplan.order[k]) : k])
                        << what << " " << fi::to_string(isa) << " trial " << trial << " sample " << k;
                ASSERT_EQ(got[n], 777) << what << " wrote past the samples";
            }
            // As the tracker runs it: ViewWarp's order is the triangle order or the mask order.
            const fi::ViewWarp vw(*lut_, isa);
            ASSERT_TRUE(vw.warp(frame, q, *lut_, got.data()).ok());
            for (std::size_t k = 0; k < n; ++k)
                ASSERT_EQ(got[k], ref[vw.order().empty() ? k : static_cast<std::size_t>(vw.order()[k])]);
        }
    }
    EXPECT_GE(crossing, 20);
}

TEST_F(Warp, OutOfFrameSamplesAreCountedAndClampedToTheBorder) {
    cv::Mat frame = wt::noise_image(200, 160, 2);
    const int n = lut_->pixel_count();
    // Half the face beyond the left edge: the count equals an independent count of the mapped coordinates.
    const Eigen::Matrix2d a = 1.3 * Eigen::Matrix2d::Identity();
    const Eigen::Vector2d b(-40, 30);
    const Eigen::Matrix2Xd src = affine(a, b);
    int expect = 0;
    for (int i = 0; i < n; ++i) {
        const auto xy = lut_->pixel_xy()[static_cast<std::size_t>(i)];
        const Eigen::Vector2d q = a * Eigen::Vector2d(xy[0], xy[1]) + b;
        expect += q.x() < 0 || q.y() < 0 || q.x() > 199 || q.y() > 159;
    }
    ASSERT_GT(expect, n / 4);
    std::vector<float> ref(static_cast<std::size_t>(n));
    std::vector<std::uint8_t> vref(static_cast<std::size_t>(n));
    const auto rr = ft::warp_float_bilinear(frame, src, *lut_, ref.data(), vref.data());
    EXPECT_EQ(rr.out_of_frame, expect);
    for (ft::WarpKernel k : kernels()) {
        std::vector<std::int16_t> fx(static_cast<std::size_t>(n));
        std::vector<std::uint8_t> v(static_cast<std::size_t>(n));
        const auto r = ft::warp_fixed(frame, ft::vertices_to_q16(src), *lut_, fx.data(), v.data(), k);
        EXPECT_NEAR(r.out_of_frame, expect, 2);
        EXPECT_EQ(std::count(v.begin(), v.end(), 0), r.out_of_frame);
        for (int i = 0; i < n; ++i) {
            const auto xy = lut_->pixel_xy()[static_cast<std::size_t>(i)];
            const Eigen::Vector2d q = a * Eigen::Vector2d(xy[0], xy[1]) + b;
            if (q.x() < -0.01) {  // clamped to column 0 (rows interpolated)
                ASSERT_EQ(v[static_cast<std::size_t>(i)], 0);
                const double y = std::clamp(q.y(), 0.0, 159.0);
                const int y0 = static_cast<int>(std::floor(y)), y1 = std::min(y0 + 1, 159);
                const double e =
                    (y1 - y) * frame.at<std::uint8_t>(y0, 0) + (y - y0) * frame.at<std::uint8_t>(y1, 0);
                ASSERT_NEAR(fx[static_cast<std::size_t>(i)] / 16.0,
                            y0 == y1 ? frame.at<std::uint8_t>(y0, 0) : e, 1.0);
            }
        }
    }
    // Entirely outside (and NaN vertices): every sample counts, nothing crashes.
    Eigen::Matrix2Xd far = affine(Eigen::Matrix2d::Identity(), Eigen::Vector2d(-5000, 9000));
    std::vector<std::int16_t> fx(static_cast<std::size_t>(n));
    EXPECT_EQ(ft::warp_fixed(frame, ft::vertices_to_q16(far), *lut_, fx.data()).out_of_frame, n);
    far.setConstant(std::nan(""));
    EXPECT_EQ(ft::warp_fixed(frame, ft::vertices_to_q16(far), *lut_, fx.data()).out_of_frame, n);
    std::vector<float> ff(static_cast<std::size_t>(n));
    EXPECT_EQ(ft::warp_float_bilinear(frame, far, *lut_, ff.data()).out_of_frame, n);
}

TEST_F(Warp, StridedViewsWarpLikeTheirCopies) {
    const cv::Mat big = wt::noise_image(800, 600, 12);
    const cv::Mat view = big(cv::Rect(37, 21, 640, 480));
    ASSERT_FALSE(view.isContinuous());
    const cv::Mat copy = view.clone();
    wt::Lcg rng(13);
    const Eigen::Matrix2Xd src = random_pose(rng);
    const int n = lut_->pixel_count();
    for (ft::WarpKernel k : kernels()) {
        std::vector<std::int16_t> a(static_cast<std::size_t>(n)), b(static_cast<std::size_t>(n));
        ASSERT_TRUE(ft::warp_fixed(view, ft::vertices_to_q16(src), *lut_, a.data(), nullptr, k).ok());
        ASSERT_TRUE(ft::warp_fixed(copy, ft::vertices_to_q16(src), *lut_, b.data(), nullptr, k).ok());
        EXPECT_EQ(a, b);
    }
    std::vector<float> a(static_cast<std::size_t>(n)), b(static_cast<std::size_t>(n));
    ft::warp_float_bilinear(view, src, *lut_, a.data());
    ft::warp_float_bilinear(copy, src, *lut_, b.data());
    EXPECT_EQ(a, b);
}

TEST_F(Warp, BadInputIsReportedNotCrashed) {
    const int n = lut_->pixel_count();
    std::vector<std::int16_t> fx(static_cast<std::size_t>(n));
    std::vector<float> ff(static_cast<std::size_t>(n));
    const Eigen::Matrix2Xd src = affine(Eigen::Matrix2d::Identity(), Eigen::Vector2d(5, 5));
    const auto q = ft::vertices_to_q16(src);
    const cv::Mat colour(100, 100, CV_8UC3, cv::Scalar(1, 2, 3));
    EXPECT_EQ(ft::warp_fixed(colour, q, *lut_, fx.data()).status, ft::WarpStatus::BadFrame);
    EXPECT_EQ(ft::warp_float_bilinear(colour, src, *lut_, ff.data()).status, ft::WarpStatus::BadFrame);
    EXPECT_EQ(ft::warp_fixed(cv::Mat(1, 1, CV_8UC1), q, *lut_, fx.data()).status, ft::WarpStatus::BadFrame);
    EXPECT_EQ(ft::warp_fixed(cv::Mat(), q, *lut_, fx.data()).status, ft::WarpStatus::BadFrame);
    const cv::Mat grey(100, 100, CV_8UC1, cv::Scalar(0));
    EXPECT_EQ(ft::warp_fixed(grey, std::span(q).first(10), *lut_, fx.data()).status,
              ft::WarpStatus::BadVertices);
    EXPECT_EQ(ft::warp_float_nearest(grey, src.leftCols(5), *lut_, ff.data()).status,
              ft::WarpStatus::BadVertices);
    if (!ft::warp_kernel_available(ft::WarpKernel::Neon)) {
        EXPECT_EQ(ft::warp_fixed(grey, q, *lut_, fx.data(), nullptr, ft::WarpKernel::Neon).status,
                  ft::WarpStatus::KernelUnavailable);
    }
    EXPECT_STRNE(ft::to_string(ft::WarpStatus::BadFrame), "ok");
}

TEST(WarpQ16, RoundsClampsAndMapsNan) {
    Eigen::Matrix2Xd v(2, 3);
    v << 1.5, -2.25, 1e9, 0.00001, std::nan(""), -1e9;
    const auto q = ft::vertices_to_q16(v);
    EXPECT_EQ(q[0], 98304);          // 1.5 * 65536
    EXPECT_EQ(q[1], 1);              // 0.00001 * 65536 = 0.655 -> 1
    EXPECT_EQ(q[2], -147456);        // -2.25
    EXPECT_EQ(q[3], -8192 * 65536);  // NaN -> far outside
    EXPECT_EQ(q[4], 8192 * 65536);
    EXPECT_EQ(q[5], -8192 * 65536);
}

TEST(WarpSupport, PoseFromEyeCornersPutsTheCornersOnTheLandmarks) {
    FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
    const auto model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    const Eigen::Vector2d right(300, 280), left(460, 262);
    const ft::Pose p = wt::pose_from_eye_corners(model, right, left);
    const Eigen::Matrix2Xd v = ft::project_weak(ft::deform_full(model, {}, {}), p);
    EXPECT_LT((v.col(53) - right).norm(), 1e-6);
    EXPECT_LT((v.col(20) - left).norm(), 1e-6);
}

// vertices_to_q16 rounds like std::llround (half away from zero) on every value it can see: random values
// over the whole clamp range, exact halves and quarters of a Q16 step, the clamp limits, and NaN.
TEST(VerticesToQ16, RoundsLikeLlroundAndClampsNan) {
    std::vector<double> v;
    wt::Lcg rng(21);
    for (int i = 0; i < 20000; ++i) v.push_back(rng.uniform(-ft::kMaxVertexPx, ft::kMaxVertexPx));
    for (int k = -2000; k <= 2000; ++k) v.push_back(k / 131072.0);  // multiples of half a Q16 step
    for (int k = -2000; k <= 2000; ++k) v.push_back(k / 262144.0 + 100.0);
    v.insert(v.end(), {ft::kMaxVertexPx, -ft::kMaxVertexPx, 0.0, -0.0, 1e300, -1e300});
    Eigen::Matrix2Xd m(2, static_cast<Eigen::Index>((v.size() + 1) / 2));
    m.setZero();
    std::copy(v.begin(), v.end(), m.data());
    const auto q = ft::vertices_to_q16(m);
    for (Eigen::Index i = 0; i < m.size(); ++i) {
        const double c = std::clamp(m.data()[i], -ft::kMaxVertexPx, ft::kMaxVertexPx);
        ASSERT_EQ(q[static_cast<std::size_t>(i)], static_cast<std::int32_t>(std::llround(c * 65536.0)))
            << "value " << m.data()[i];
    }
    Eigen::Matrix2Xd nan(2, 1);
    nan << std::numeric_limits<double>::quiet_NaN(), 1.0;
    EXPECT_EQ(ft::vertices_to_q16(nan)[0], static_cast<std::int32_t>(std::llround(-ft::kMaxVertexPx * 65536.0)));
}
