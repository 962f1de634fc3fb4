// The accuracy target on the real sequence: Talking Face frames 0-499, model trained on 0:500:20,
// started from a landmark fit of frame 0 only, every frame tracked by the fixed-point product path.
#include <gtest/gtest.h>

#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/tracker.hpp"
#include "test_data.hpp"
#include "tracker_fixture.hpp"

namespace ft = facecap::tracker;
using namespace facecap::test;

TEST(TalkingFace, WholeSequenceMeetsTheTarget) {
    FACECAP_REQUIRE_DATA("talking_face/points/franck_00499.pts");
    const auto& b = talking_face_training().bundle;
    ft::AdaptOptions opt;
    opt.aus = b.selection;
    const ft::ImageFit start = ft::fit_image(b.model, b.shape, ft::read_pts(talking_face_points(0)), opt);
    for (auto kind : {ft::TrackerKind::Fixed, ft::TrackerKind::Float}) {
        auto tracker = ft::make_tracker(b, kind);
        tracker->reset({start.pose, start.alpha});
        ft::ShapedModel shaped(b.model, b.base(), b.selection);
        std::vector<ft::FrameScore> scores;
        for (int i = 0; i < 500; ++i) {
            const ft::TrackResult r = tracker->track(talking_face_frame(i));
            const Eigen::Matrix2Xd v = shaped.project(r.params);
            scores.push_back(ft::score_frame(&v, ft::read_pts(talking_face_points(i))));
        }
        const ft::ErrorSummary s = ft::summarize(scores);
        std::printf("%s: mean %.4f max %.4f\n", ft::to_string(kind), s.mean, s.max);
        EXPECT_EQ(s.missing, 0);
        EXPECT_LE(s.mean, 0.030) << ft::to_string(kind);
        EXPECT_EQ(s.over08, 0) << ft::to_string(kind);
    }
}
