// Heap allocations of the fixed-point tracker after warm-up, counted by replacing the global operator new in
// this test binary; also checks the packed SIMD and scalar kernels agree exactly with each other and with the
// unpacked reference formula.
// GCC 12 flags free() in the replacement operator delete once the standard allocators are inlined into it.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/internal/fixed_dot.hpp"
#include "facecap/tracker/internal/span_warp.hpp"
#include "facecap/tracker/tracker.hpp"
#include "facecap/tracker/warp.hpp"
#include "test_data.hpp"
#include "tracker_fixture.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t n) {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
    return ::operator new(n);
}
void operator delete(void* p) noexcept {
    std::free(p);
}
void operator delete[](void* p) noexcept {
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
    std::free(p);
}

namespace ft = facecap::tracker;
namespace fi = facecap::tracker::internal;
using facecap::test::talking_face_frame;
using facecap::test::talking_face_points;
using facecap::test::talking_face_training;

#define REQUIRE_TF() FACECAP_REQUIRE_DATA("talking_face/points/franck_00480.pts")

namespace {

// Counts operator new calls while alive.
class AllocationCounter {
  public:
    AllocationCounter() {
        g_allocations = 0;
        g_counting = true;
    }
    ~AllocationCounter() { g_counting = false; }
    long count() const { return g_allocations.load(); }
};

ft::FaceParams landmark_start(const ft::ModelBundle& b, int frame) {
    ft::AdaptOptions opt;
    opt.aus = b.selection;
    const ft::ImageFit f = ft::fit_image(b.model, b.shape, ft::read_pts(talking_face_points(frame)), opt);
    return {f.pose, f.alpha};
}

std::vector<cv::Mat> frames(int first, int count) {
    std::vector<cv::Mat> f;
    for (int i = first; i < first + count; ++i) f.push_back(talking_face_frame(i));
    return f;
}

template <class T>
concept TracksIntoResult = requires(T& t, const cv::Mat& m, ft::TrackResult& r) {
    t.track(m, r);
};

// Tracks `seq` with the allocation-free entry point where the tracker has one.
template <class T>
long allocations_tracking(T& tracker, const std::vector<cv::Mat>& seq, int warm_up, bool& available) {
    if constexpr (TracksIntoResult<T>) {
        available = true;
        ft::TrackResult r;
        for (int i = 0; i < warm_up; ++i) tracker.track(seq[static_cast<std::size_t>(i)], r);
        AllocationCounter c;
        for (std::size_t i = static_cast<std::size_t>(warm_up); i < seq.size(); ++i) tracker.track(seq[i], r);
        return c.count();
    } else {
        available = false;
        return -1;
    }
}

}  // namespace

// The counter sees allocations at all (otherwise a zero below would prove nothing).
TEST(TrackerAlloc, CounterSeesAllocations) {
    AllocationCounter c;
    std::vector<int>* volatile v = new std::vector<int>(100);  // volatile: the allocation cannot be elided
    delete v;
    EXPECT_GE(c.count(), 2);
}

// One evaluation (projection, warp, error, update) allocates nothing after the first.
TEST(TrackerAlloc, FixedEvaluationAllocatesNothing) {
    REQUIRE_TF();
    const auto& b = talking_face_training().bundle;
    auto tracker = ft::make_tracker(b, ft::TrackerKind::Fixed);
    const ft::FaceParams start = landmark_start(b, 0);
    const std::vector<cv::Mat> seq = frames(0, 12);
    Eigen::VectorXd p = start.to_vector(), dp(p.size());
    tracker->evaluate(seq[0], 0, p, dp);
    long allocations = 0;
    double energy = 0;
    {
        AllocationCounter c;
        for (const auto& f : seq) {
            energy += tracker->evaluate(f, 0, p, dp);
            p += 0.5 * dp;
        }
        allocations = c.count();
    }
    EXPECT_EQ(allocations, 0);
    EXPECT_TRUE(std::isfinite(energy));
    EXPECT_GT(dp.norm(), 0);
}

// N tracked frames after warm-up allocate nothing.
TEST(TrackerAlloc, FixedTrackingAllocatesNothingAfterWarmUp) {
    REQUIRE_TF();
    const auto& b = talking_face_training().bundle;
    auto tracker = ft::make_tracker(b, ft::TrackerKind::Fixed);
    tracker->reset(landmark_start(b, 0));
    const std::vector<cv::Mat> seq = frames(0, 40);
    bool available = false;
    const long allocations = allocations_tracking(*tracker, seq, 5, available);
    if (!available)
        GTEST_SKIP() << "Tracker has no allocation-free track(frame, TrackResult&) yet: the value-returning "
                        "track() allocates the result's AU vector every frame";
    EXPECT_EQ(allocations, 0) << "over " << seq.size() - 5 << " frames";
}

// The packed path: SIMD and scalar kernels give identical integers and error/update, and agree with the
// unpacked reference formula to rounding.
TEST(TrackerAlloc, PackedKernelsAgree) {
    REQUIRE_TF();
    const auto& b = talking_face_training().bundle;
    const auto& q = b.quantized[0];
    const fi::PackedView pv = fi::pack_view(q);
    ft::ShapedModel shaped(b.model, b.base(), b.selection);
    fi::AlignedI16 samples(static_cast<std::size_t>(pv.padded_pixels()));
    std::vector<std::int16_t> centred(static_cast<std::size_t>(q.pixels));
    std::vector<double> dp_ref(static_cast<std::size_t>(q.params)), dp_s(dp_ref.size()), dp_v(dp_ref.size());
    std::vector<std::int64_t> dots_s(static_cast<std::size_t>(pv.error_rows + pv.update_rows)),
        dots_v(dots_s.size());
    for (int frame : {0, 137, 499}) {
        const cv::Mat img = talking_face_frame(frame);
        const ft::FaceParams p0 = landmark_start(b, frame);
        for (double dx : {0.0, 5.0, -9.0}) {
            ft::FaceParams p = p0;
            p.pose.tx += dx;
            ASSERT_TRUE(
                ft::warp_fixed(img, ft::vertices_to_q16(shaped.project(p)), b.views[0].lut, samples.data())
                    .ok());
            const int rows = pv.error_rows + pv.update_rows;
            fi::packed_dots(pv, 0, rows, samples.data(), dots_s.data(), fi::Isa::Scalar);
            fi::FixedEvalState ss;
            const double es = fi::packed_error(pv, b.views[0].cx, samples.data(), ss, fi::Isa::Scalar);
            fi::packed_update(pv, samples.data(), ss, dp_s.data(), fi::Isa::Scalar);
            // Every vector ISA this CPU has (SSE2 and AVX2, or NEON) gives the scalar kernel's numbers.
            for (fi::Isa k : fi::available_isas()) {
                if (k == fi::Isa::Scalar) continue;
                fi::packed_dots(pv, 0, rows, samples.data(), dots_v.data(), k);
                EXPECT_EQ(dots_s, dots_v) << fi::to_string(k);
                fi::FixedEvalState sv;
                const double ev = fi::packed_error(pv, b.views[0].cx, samples.data(), sv, k);
                fi::packed_update(pv, samples.data(), sv, dp_v.data(), k);
                EXPECT_EQ(es, ev) << fi::to_string(k);
                EXPECT_EQ(dp_s, dp_v) << fi::to_string(k);
            }
            const double ref =
                fi::fast_error_and_update(q, b.views[0].cx, samples.data(), centred.data(), dp_ref.data());
            EXPECT_NEAR(es, ref, 1e-9 * ref + 1e-15) << "frame " << frame << " dx " << dx;
            for (std::size_t k = 0; k < dp_ref.size(); ++k)
                EXPECT_NEAR(dp_s[k], dp_ref[k], 1e-9 * (std::abs(dp_ref[k]) + 1e-3)) << "parameter " << k;
            // The dot products themselves against a plain int64 loop over the unpacked rows.
            for (int k = 0; k < q.modes; ++k)
                EXPECT_EQ(dots_s[static_cast<std::size_t>(1 + k)],
                          fi::dot_i16_scalar(q.modes_q.row(k), samples.data(), q.pixels));
            // Tables packed in the triangle warp's order against its samples: the same integers and figures.
            const fi::TrianglePlan tp = fi::TrianglePlan::build(b.views[0].lut);
            const fi::PackedView pt = fi::pack_view(q, tp.order);
            fi::AlignedI16 permuted(static_cast<std::size_t>(pt.padded_pixels()));
            for (int k = 0; k < tp.samples(); ++k)
                permuted.data()[k] = samples.data()[tp.order[static_cast<std::size_t>(k)]];
            fi::packed_dots(pt, 0, rows, permuted.data(), dots_v.data(), fi::Isa::Scalar);
            EXPECT_EQ(dots_s, dots_v) << "triangle order";
            fi::FixedEvalState st;
            EXPECT_EQ(es, fi::packed_error(pt, b.views[0].cx, permuted.data(), st, fi::Isa::Scalar));
            fi::packed_update(pt, permuted.data(), st, dp_v.data(), fi::Isa::Scalar);
            EXPECT_EQ(dp_s, dp_v) << "triangle order";
        }
    }
    EXPECT_THROW(fi::pack_view(q, std::vector<int>(3)), std::invalid_argument);
}

// The tracker's warps (every ISA's span warp with and without the SpanWarpPlan fast path, and its triangle warp)
// gives warp_fixed's samples and out-of-frame count exactly, inside the frame, across its borders and where
// the fast path ends.
TEST(TrackerAlloc, SpanWarpMatchesWarpFixed) {
    REQUIRE_TF();
    const auto& b = talking_face_training().bundle;
    const auto& lut = b.views[0].lut;
    ft::ShapedModel shaped(b.model, b.base(), b.selection);
    const std::size_t n = static_cast<std::size_t>(lut.pixel_count());
    // One sentinel past the pixels: the span warp writes exactly pixel_count() samples.
    std::vector<std::int16_t> ref(n), got(n + 1);
    const fi::SpanWarpPlan plan = fi::SpanWarpPlan::build(lut);
    const fi::TrianglePlan tplan = fi::TrianglePlan::build(lut);
    EXPECT_TRUE(plan.usable);
    ASSERT_EQ(tplan.samples(), lut.pixel_count());
    {  // the triangle order is a permutation of the mask pixels
        std::vector<int> sorted = tplan.order;
        std::sort(sorted.begin(), sorted.end());
        for (int k = 0; k < lut.pixel_count(); ++k) ASSERT_EQ(sorted[static_cast<std::size_t>(k)], k);
    }
    int checked = 0, crossing = 0, covered = 0;
    // Returns whether the plan's fast test held (all spans inside without a per-span test).
    const auto compare = [&](const cv::Mat& img, const ft::FaceParams& p, const char* what) {
        const auto q16 = ft::vertices_to_q16(shaped.project(p));
        const ft::WarpResult a = ft::warp_fixed(img, q16, lut, ref.data(), nullptr, ft::WarpKernel::Scalar);
        EXPECT_TRUE(a.ok()) << what;
        // Every ISA's span warp, with and without the plan, and its triangle warp (samples permuted).
        for (fi::Isa isa : fi::available_isas())
            for (int variant = 0; variant < 3; ++variant) {
                got[n] = 12345;
                const ft::WarpResult r =
                    variant == 2 ? fi::warp_fixed_triangles(img, q16, lut, tplan, got.data(), isa)
                                 : fi::warp_fixed_spans(img, q16, lut, got.data(), isa, variant == 1 ? &plan : nullptr);
                EXPECT_TRUE(r.ok()) << what;
                EXPECT_EQ(a.out_of_frame, r.out_of_frame) << what << " " << fi::to_string(isa) << " " << variant;
                bool same = true;
                for (std::size_t k = 0; k < n; ++k)
                    same = same && got[k] == ref[variant == 2 ? static_cast<std::size_t>(tplan.order[k]) : k];
                EXPECT_TRUE(same) << what << " " << fi::to_string(isa) << " " << variant;
                EXPECT_EQ(got[n], 12345) << what;
            }
        const bool covers = plan.covers(img, q16);
        if (covers) {
            EXPECT_EQ(a.out_of_frame, 0) << what;
        }
        ++checked;
        covered += covers ? 1 : 0;
        crossing += a.out_of_frame > 0 && a.out_of_frame < lut.pixel_count() ? 1 : 0;
        return covers;
    };
    for (int frame : {0, 250}) {
        const cv::Mat img = talking_face_frame(frame);
        const ft::FaceParams p0 = landmark_start(b, frame);
        for (double dx : {0.0, -330.0, -380.0, 250.0, 300.0})
            for (double dy : {0.0, -230.0, 260.0})
                for (double ds : {1.0, 0.6, 1.7}) {
                    ft::FaceParams p = p0;
                    p.pose.tx += dx, p.pose.ty += dy, p.pose.scale *= ds, p.pose.rz += dx / 40;
                    compare(img, p, "grid");
                }
        // Random poses and expressions around the face, some across the borders (sub-pixel positions,
        // rotations and shears exercise every bilinear weight).
        cv::RNG rng(static_cast<std::uint64_t>(frame) + 7);
        for (int k = 0; k < 200; ++k) {
            ft::FaceParams p = p0;
            p.pose.rx += rng.uniform(-20.0, 20.0), p.pose.ry += rng.uniform(-25.0, 25.0);
            p.pose.rz += rng.uniform(-40.0, 40.0), p.pose.scale *= rng.uniform(0.4, 2.5);
            p.pose.tx += rng.uniform(-420.0, 420.0), p.pose.ty += rng.uniform(-320.0, 320.0);
            for (double& a : p.alpha) a += rng.uniform(-0.6, 0.6);
            compare(img, p, "random");
        }
        // A frame whose rows are far apart (stride above the SSE2 sampler's 32767 bytes: scalar fallback).
        cv::Mat wide(img.rows, 33000, CV_8UC1, cv::Scalar(0));
        img.copyTo(wide(cv::Rect(0, 0, img.cols, img.rows)));
        compare(wide(cv::Rect(0, 0, img.cols, img.rows)), p0, "stride 33000");
    }
    // Where the plan's fast path and the per-span test meet: move the face towards each border in sub-pixel
    // steps until the fast test fails, and on until the face crosses the border.
    int flips = 0;
    const int grid_and_random = checked;
    for (int frame : {0, 250}) {
        const cv::Mat img = talking_face_frame(frame);
        const ft::FaceParams p0 = landmark_start(b, frame);
        constexpr std::pair<double, double> kDirections[] = {{1.0, 0.0}, {-1.0, 0.0}, {0.0, 1.0}, {0.0, -1.0}};
        for (const auto& [ux, uy] : kDirections) {
            bool was = true;
            int after = -1;
            for (int k = 0; k < 800 && after < 40; ++k) {
                ft::FaceParams p = p0;
                p.pose.tx += ux * 0.73 * k, p.pose.ty += uy * 0.73 * k, p.pose.rz += 0.01 * k;
                const bool now = compare(img, p, "border scan");
                if (was && !now) ++flips, after = 0;
                if (after >= 0) ++after;
                was = now;
            }
        }
    }
    EXPECT_GE(flips, 8) << "the scans never reached the end of the fast path";
    EXPECT_GT(covered, 100) << "too few poses on the fast path";
    EXPECT_GT(crossing, 40) << "too few poses across the frame border to test the slow path";
    // Errors as warp_fixed reports them.
    for (fi::Isa isa : fi::available_isas()) {
        const std::vector<std::int32_t> zeros(2 * static_cast<std::size_t>(lut.vertex_count())), few(4);
        EXPECT_EQ(fi::warp_fixed_spans(cv::Mat(1, 1, CV_8UC1), zeros, lut, got.data(), isa).status,
                  ft::WarpStatus::BadFrame);
        EXPECT_EQ(fi::warp_fixed_spans(talking_face_frame(0), few, lut, got.data(), isa).status,
                  ft::WarpStatus::BadVertices);
        EXPECT_EQ(fi::warp_fixed_triangles(cv::Mat(1, 1, CV_8UC1), zeros, lut, tplan, got.data(), isa).status,
                  ft::WarpStatus::BadFrame);
        EXPECT_EQ(fi::warp_fixed_triangles(talking_face_frame(0), few, lut, tplan, got.data(), isa).status,
                  ft::WarpStatus::BadVertices);
    }
    EXPECT_EQ(grid_and_random, 2 * (90 / 2 + 200 + 1));
    std::printf("span warp: %d poses, %d on the plan's fast path, %d across the border, %d fast-path ends "
                "(plan: e = %.4f, rounding margin %d Q16)\n",
                checked, covered, crossing, flips, static_cast<double>(plan.extrapolation_q30) / (1 << 30),
                plan.margin_q16);
}
