// Enrolment without landmark files (issue 10): frame picking on real Talking Face frames (blur rejection,
// spread), the automatic first fit with the generic IMM bundle, and (FACECAP_ENROL_SLOW) the whole
// enrolment of the Talking Face actor measured by the error measure over frames 0-499.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "facecap/tracker/enrol.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/pick.hpp"
#include "facecap/tracker/tracker.hpp"
#include "test_data.hpp"
#include "tracker_fixture.hpp"

namespace ft = facecap::tracker;
namespace fs = std::filesystem;
using facecap::test::talking_face_frame;
using facecap::test::talking_face_points;

namespace {

#ifndef FACECAP_GENERIC_MODEL
#define FACECAP_GENERIC_MODEL ""
#endif

// The generic bundle built by the `generic_model` target; a missing artefact fails when data is required.
const ft::ModelBundle* generic_bundle() {
    static std::unique_ptr<ft::ModelBundle> b;
    if (!b && fs::exists(FACECAP_GENERIC_MODEL))
        b = std::make_unique<ft::ModelBundle>(ft::load_bundle(FACECAP_GENERIC_MODEL));
    return b.get();
}

#define REQUIRE_GENERIC()                                                                                  \
    do {                                                                                                   \
        FACECAP_REQUIRE_DATA("imm_face_db/01-1m.asf");                                                     \
        if (!generic_bundle()) {                                                                           \
            if (facecap::test::data_required())                                                            \
                FAIL() << "generic model missing: '" FACECAP_GENERIC_MODEL "'";                            \
            GTEST_SKIP() << "generic model not built: '" FACECAP_GENERIC_MODEL "' (target generic_model)"; \
        }                                                                                                  \
    } while (0)

}  // namespace

#ifndef FACECAP_ENROL_SLOW

namespace {
double frame_error(const ft::ModelBundle& b, const ft::FaceParams& p, int frame) {
    const Eigen::Matrix2Xd v = ft::fit_vertices(b, p);
    return ft::score_frame(&v, ft::read_pts(talking_face_points(frame))).error;
}
}  // namespace

TEST(Pick, SharpnessFallsWithBlur) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    const cv::Mat f = talking_face_frame(100);
    cv::Mat blurred;
    cv::GaussianBlur(f, blurred, cv::Size(0, 0), 2.0);
    const double s = ft::sharpness(f), sb = ft::sharpness(blurred);
    EXPECT_GT(s, 0);
    EXPECT_LT(sb, 0.25 * s);
    // A region restricts the measure; an empty region is the whole frame.
    EXPECT_DOUBLE_EQ(ft::sharpness(f, cv::Rect()), s);
    EXPECT_NE(ft::sharpness(f, cv::Rect(200, 100, 300, 300)), s);
    EXPECT_THROW(ft::sharpness(cv::Mat()), std::invalid_argument);
}

// 50 real frames (0:500:10) plus blurred copies of 8 of them and an exact duplicate of one: the blurred
// copies are flagged and never picked, the duplicate pair is never picked together, and the 30 picks
// are spread (greedy farthest-point: every unpicked sharp frame is nearer to a pick than any two picks are
// to each other).
TEST(Pick, RejectsBlurAndSpreadsThePicks) {
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    std::vector<cv::Mat> frames;
    std::vector<int> source;
    for (int i = 0; i < 500; i += 10) {
        frames.push_back(talking_face_frame(i));
        source.push_back(i);
    }
    const std::size_t real = frames.size();
    for (std::size_t k : {2u, 7u, 13u, 21u, 28u, 34u, 40u, 47u}) {
        cv::Mat b;
        cv::GaussianBlur(frames[k], b, cv::Size(0, 0), 1.5 + 0.25 * static_cast<double>(k % 4));
        frames.push_back(b);
        source.push_back(-source[k]);
    }
    frames.push_back(frames[5].clone());  // an exact duplicate of frame 50
    source.push_back(50);

    std::vector<Eigen::VectorXd> desc;
    std::vector<double> sharp;
    for (const auto& f : frames) {
        desc.push_back(ft::appearance_descriptor(f));
        sharp.push_back(ft::sharpness(f));
    }
    ft::PickOptions opt;
    opt.count = 30;
    const ft::PickResult r = ft::pick_frames(desc, sharp, opt);
    ASSERT_EQ(r.picked.size(), 30u);
    for (std::size_t i = real; i < real + 8; ++i) {
        EXPECT_TRUE(r.blurred[i]) << "blurred copy of frame " << -source[i];
        EXPECT_EQ(std::count(r.picked.begin(), r.picked.end(), static_cast<int>(i)), 0)
            << "blurred copy picked";
    }
    int real_blurred = 0;
    for (std::size_t i = 0; i < real; ++i) real_blurred += r.blurred[i] ? 1 : 0;
    EXPECT_EQ(real_blurred, 0) << "a real Talking Face frame was taken for blurred";
    const bool dup_a = std::count(r.picked.begin(), r.picked.end(), 5) > 0;
    const bool dup_b = std::count(r.picked.begin(), r.picked.end(), static_cast<int>(frames.size() - 1)) > 0;
    EXPECT_FALSE(dup_a && dup_b) << "a frame and its exact duplicate were both picked";
    std::vector<int> sorted = r.picked;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "a frame picked twice";

    // The covering property, in the z-scored space pick_frames uses.
    std::vector<std::size_t> ok;
    for (std::size_t i = 0; i < frames.size(); ++i)
        if (!r.blurred[i]) ok.push_back(i);
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(desc[0].size()), var = mean;
    for (std::size_t i : ok) mean += desc[i];
    mean /= static_cast<double>(ok.size());
    for (std::size_t i : ok) var += (desc[i] - mean).cwiseAbs2();
    var /= static_cast<double>(ok.size());
    auto z = [&](std::size_t i) {
        Eigen::VectorXd v = desc[i] - mean;
        for (Eigen::Index k = 0; k < v.size(); ++k) v[k] = var[k] > 1e-18 ? v[k] / std::sqrt(var[k]) : 0.0;
        return v;
    };
    double separation = std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < r.picked.size(); ++a)
        for (std::size_t b = a + 1; b < r.picked.size(); ++b)
            separation = std::min(
                separation,
                (z(static_cast<std::size_t>(r.picked[a])) - z(static_cast<std::size_t>(r.picked[b]))).norm());
    double cover = 0;
    for (std::size_t i : ok) {
        double d = std::numeric_limits<double>::infinity();
        for (int p : r.picked) d = std::min(d, (z(i) - z(static_cast<std::size_t>(p))).norm());
        cover = std::max(cover, d);
    }
    EXPECT_LE(cover, separation + 1e-9);
    EXPECT_GT(separation, 0);
}

TEST(Pick, FewerSharpFramesThanCountAndBadInput) {
    std::vector<Eigen::VectorXd> d(4, Eigen::VectorXd::Zero(3));
    for (int i = 0; i < 4; ++i) d[static_cast<std::size_t>(i)][0] = i;
    const ft::PickResult r = ft::pick_frames(d, {10, 10, 1, 10}, {30, 0.5});
    EXPECT_EQ(r.picked.size(), 3u);
    EXPECT_TRUE(r.blurred[2]);
    EXPECT_THROW(ft::pick_frames(d, {1, 2}, {}), std::invalid_argument);
}

// The automatic first fit of real frames with the generic model, no landmark file: the face is found.
TEST(Enrol, FirstFitFindsTheFace) {
    REQUIRE_GENERIC();
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00000.jpg");
    for (int i : {0, 240}) {
        const ft::FrameFit f = ft::first_fit(*generic_bundle(), talking_face_frame(i));
        ASSERT_TRUE(f.fitted) << f.reason;
        const double e = frame_error(*generic_bundle(), f.params, i);
        std::printf("first fit of frame %d: error %.4f, relative residual %.2f\n", i, e, f.relative);
        EXPECT_LT(e, 0.10) << "frame " << i;
    }
}

// A frame without a face is reported, not fitted, and does not throw.
TEST(Enrol, FrameWithoutFaceIsNotFitted) {
    REQUIRE_GENERIC();
    const cv::Mat flat(576, 720, CV_8UC1, cv::Scalar(128));
    ft::FrameFit f;
    ASSERT_NO_THROW(f = ft::first_fit(*generic_bundle(), flat));
    EXPECT_FALSE(f.fitted);
    EXPECT_FALSE(f.reason.empty());
    EXPECT_THROW(ft::first_fit(*generic_bundle(), cv::Mat()), std::invalid_argument);
}

#else  // FACECAP_ENROL_SLOW

// The measurement of issue 10 (docs/accuracy.md, "Enrolment without landmarks"): the Talking Face actor
// enrolled from scratch — 30 frames picked from 0-499 by appearance, fitted automatically with the generic
// IMM bundle, bootstrapped 3 rounds, an actor bundle trained from the kept fits, frames 0-499 tracked by the
// fixed tracker from an automatic start. No landmark file is read until the scoring.
TEST(EnrolSlow, TalkingFaceFromScratch) {
    REQUIRE_GENERIC();
    FACECAP_REQUIRE_DATA("talking_face/images/franck_00499.jpg");
    const ft::ModelBundle& generic = *generic_bundle();
    std::vector<cv::Mat> all;
    std::vector<Eigen::VectorXd> desc;
    std::vector<double> sharp;
    for (int i = 0; i < 500; ++i) {
        all.push_back(talking_face_frame(i));
        desc.push_back(ft::appearance_descriptor(all.back()));
        sharp.push_back(
            ft::sharpness(all.back(), cv::Rect(all.back().cols / 5, all.back().rows / 5,
                                               all.back().cols * 3 / 5, all.back().rows * 3 / 5)));
    }
    const ft::PickResult pick = ft::pick_frames(desc, sharp, {30, 0.5});
    ASSERT_EQ(pick.picked.size(), 30u);
    std::vector<int> picked = pick.picked;
    std::sort(picked.begin(), picked.end());
    std::vector<ft::EnrolFrame> frames;
    for (int i : picked) frames.push_back({"franck_" + std::to_string(i), all[static_cast<std::size_t>(i)]});

    ft::EnrolOptions opt;
    opt.bundle.name = "franck_auto";
    opt.bundle.created = "2026-01-01T00:00:00Z";
    const ft::EnrolResult res = ft::enrol(generic, frames, opt);
    ASSERT_EQ(res.rounds.size(), 4u);

    // The fits of the picked frames, per round kept, against the ground truth (scored only here).
    std::vector<ft::FrameScore> fit_scores;
    for (std::size_t k = 0; k < frames.size(); ++k) {
        ASSERT_TRUE(res.fits[k].fitted) << frames[k].name << ": " << res.fits[k].reason;
        const Eigen::Matrix2Xd v = ft::fit_vertices(generic, res.fits[k].params);
        fit_scores.push_back(ft::score_frame(&v, ft::read_pts(talking_face_points(picked[k]))));
    }
    const ft::ErrorSummary fs_sum = ft::summarize(fit_scores);

    // Floor of the generic shape: pose and AUs fitted to the ground-truth landmarks with the generic shape.
    std::vector<ft::FrameScore> floor_scores;
    ft::AdaptOptions aopt;
    aopt.aus = generic.selection;
    for (int i : picked) {
        const ft::Landmarks lm = ft::read_pts(talking_face_points(i));
        const ft::ImageFit f = ft::fit_image(generic.model, generic.shape, lm, aopt);
        const Eigen::Matrix2Xd v = ft::fitted_vertices(generic.model, generic.shape, generic.selection, f);
        floor_scores.push_back(ft::score_frame(&v, lm));
    }
    const ft::ErrorSummary floor_sum = ft::summarize(floor_scores);

    const ft::ModelBundle actor = ft::train_actor(generic, frames, res.fits, res.shape, opt.bundle);
    auto tracker = ft::make_tracker(actor, ft::TrackerKind::Fixed);
    const ft::TrackResult start = tracker->acquire(all[0]);
    tracker->reset(start.params);
    std::vector<ft::FrameScore> scores;
    int tracking = 0;
    for (int i = 0; i < 500; ++i) {
        const ft::TrackResult r = tracker->track(all[static_cast<std::size_t>(i)]);
        tracking += r.state == ft::TrackState::Tracking ? 1 : 0;
        const Eigen::Matrix2Xd v = ft::fit_vertices(actor, r.params);
        scores.push_back(ft::score_frame(&v, ft::read_pts(talking_face_points(i))));
    }
    const ft::ErrorSummary sum = ft::summarize(scores);
    std::printf("rounds (mean relative residual):");
    for (const auto& r : res.rounds) std::printf(" %.2f", r.mean_relative);
    std::printf(", kept %d\n", res.best_round);
    std::printf(
        "picked-frame fits: mean %.4f max %.4f; generic-shape floor (landmark fit): mean %.4f max %.4f\n",
        fs_sum.mean, fs_sum.max, floor_sum.mean, floor_sum.max);
    std::printf(
        "tracked 0-499 (fixed, automatic start quality %.2f): mean %.4f median %.4f p90 %.4f max %.4f, %d "
        "tracking\n",
        start.relative, sum.mean, sum.median, sum.p90, sum.max, tracking);

    // Measured 2026-12-13: fits 0.0550 / 0.0735; tracked mean 0.0564, max 0.0727, 500 tracking.
    EXPECT_LT(fs_sum.mean, 0.065);
    EXPECT_EQ(sum.missing, 0);
    EXPECT_LT(sum.mean, 0.066);
    EXPECT_LT(sum.max, 0.09);
    EXPECT_GE(tracking, 495);
    // The generic shape bounds what a fit with it can reach: the automatic fits are not far above that floor.
    EXPECT_LT(fs_sum.mean, floor_sum.mean + 0.03);
}

#endif
