// Landmark files: the real .pts/.asf files parse; damaged ones are refused naming file, line and problem.
#include <regex>

#include <gtest/gtest.h>

#include "facecap/tracker/error.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/landmark_check.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

TEST(Landmarks, RealFiles) {
    FACECAP_REQUIRE_DATA("imm_face_db/01-1m.asf");
    const auto pts = ft::read_pts(data_dir() / "talking_face/points/franck_00000.pts");
    ASSERT_EQ(pts.points.size(), 68u);
    EXPECT_DOUBLE_EQ(pts.points[0].x(), 259.975);
    const auto asf = ft::read_asf(data_dir() / "imm_face_db/01-1m.asf", 640, 480);
    ASSERT_EQ(asf.points.size(), 58u);
    EXPECT_NEAR(asf.points[0].x(), 0.35763609 * 640, 1e-9);
    const auto extra = ft::read_asf(data_dir() / "imm_face_db/14-5f.asf", 640, 480);  // carries 3 user fields
    EXPECT_EQ(extra.points.size(), 58u);
}

TEST(Landmarks, ScoredPointsAreTheFifteen) {
    EXPECT_EQ(ft::scored_points(ft::Markup::Fgnet68).size(), 15u);
    EXPECT_EQ(ft::scored_points(ft::Markup::Ibug68).size(), 15u);
    EXPECT_EQ(ft::scored_points(ft::Markup::Imm58).size(), 14u);  // IMM has no nose tip
}

TEST(Landmarks, ErrorMeasureIsExact) {
    // Ground truth = the model's own points shifted by 2 px: the error is 2 / IOD exactly.
    ft::Landmarks gt;
    gt.markup = ft::Markup::Fgnet68;
    gt.points.assign(68, Eigen::Vector2d::Zero());
    Eigen::Matrix2Xd v = Eigen::Matrix2Xd::Zero(2, 113);
    for (const auto* p : ft::scored_points(ft::Markup::Fgnet68)) {
        v.col(p->candide3[0]) = Eigen::Vector2d(10.0 * p->candide3[0], 3.0 * p->fgnet68);
        gt.points[static_cast<std::size_t>(p->fgnet68)] = v.col(p->candide3[0]) + Eigen::Vector2d(0, 2);
    }
    const double iod = (gt.points[27] - gt.points[32]).norm();
    const ft::FrameScore s = ft::score_frame(&v, gt);
    EXPECT_NEAR(s.error, 2.0 / iod, 1e-12);
    EXPECT_FALSE(ft::score_frame(nullptr, gt).fitted);
    const ft::ErrorSummary sum = ft::summarize({s, ft::score_frame(nullptr, gt)});
    EXPECT_EQ(sum.frames, 2);
    EXPECT_EQ(sum.missing, 1);
    EXPECT_NEAR(sum.mean, 2.0 / iod, 1e-12);
}

struct BadText {
    const char* name;
    const char* text;
    const char* expect;
};
void PrintTo(const BadText& b, std::ostream* os) { *os << b.name; }

class PtsCorrupt : public ::testing::TestWithParam<BadText> {};
TEST_P(PtsCorrupt, Refused) {
    try {
        ft::parse_pts(GetParam().text, "bad.pts");
        FAIL() << "accepted";
    } catch (const ft::InputError& e) {
        EXPECT_TRUE(std::regex_search(e.what(), std::regex(GetParam().expect))) << e.what();
    }
}
const BadText kBadPts[] = {
    {"empty", "", "^bad\\.pts: unexpected end of file"},
    {"no count", "version: 1\n{\n1 2\n}\n", "^bad\\.pts:2: '\\{' before 'n_points:'"},
    {"wrong count", "version: 1\nn_points: 3\n{\n1 2\n3 4\n5 6\n}\n", "has 3 points, the fgnet68 markup has 68"},
    {"junk header", "hello\n", "^bad\\.pts:1: expected 'version:'"},
    {"truncated", "version: 1\nn_points: 68\n{\n1 2\n3 4\n", "end of file .*point 2"},
    {"bad number", "version: 1\nn_points: 68\n{\n1 2\n3 x\n", "^bad\\.pts:5: point y: 'x' is not a number"},
};
INSTANTIATE_TEST_SUITE_P(Table, PtsCorrupt, ::testing::ValuesIn(kBadPts), [](const auto& param_info) {
    std::string n = param_info.param.name;
    for (char& c : n)
        if (!isalnum(static_cast<unsigned char>(c))) c = '_';
    return n;
});

class AsfCorrupt : public ::testing::TestWithParam<BadText> {};
TEST_P(AsfCorrupt, Refused) {
    try {
        ft::parse_asf(GetParam().text, "bad.asf", 640, 480);
        FAIL() << "accepted";
    } catch (const ft::InputError& e) {
        EXPECT_TRUE(std::regex_search(e.what(), std::regex(GetParam().expect))) << e.what();
    }
}
const BadText kBadAsf[] = {
    {"empty", "", "^bad\\.asf: unexpected end of file"},
    {"wrong count", "12\n", "has 12 points, the imm58 markup has 58"},
    {"short line", "58\n0 4 0.5 0.5 0 0\n", "^bad\\.asf:2: point 0: expected 7 to 10 fields, found 6"},
    {"wrong number", "58\n0 4 0.5 0.5 3 0 1\n", "^bad\\.asf:2: point number 3, expected 0"},
    {"far outside", "58\n0 4 7.5 0.5 0 0 1\n", "^bad\\.asf:2: relative coordinate far outside"},
    {"truncated", "58\n0 4 0.5 0.5 0 0 1\n", "end of file .*point 1"},
};
INSTANTIATE_TEST_SUITE_P(Table, AsfCorrupt, ::testing::ValuesIn(kBadAsf), [](const auto& param_info) {
    std::string n = param_info.param.name;
    for (char& c : n)
        if (!isalnum(static_cast<unsigned char>(c))) c = '_';
    return n;
});

TEST(Landmarks, EveryTruncationOfARealFileRefused) {
    FACECAP_REQUIRE_DATA("talking_face/points/franck_00000.pts");
    const std::string text = facecap::test::read_file(data_dir() / "talking_face/points/franck_00000.pts");
    const std::size_t close = text.rfind('}');
    for (std::size_t cut = 0; cut < close; cut += 3)
        EXPECT_THROW(ft::parse_pts(text.substr(0, cut), "cut.pts"), ft::InputError) << cut;
}

// Issue 22 defect 4: points far outside the image (100000 px, 1e300) or all coincident are refused with the
// file and the point named, instead of an absurd or scale-0 fit.
TEST(Landmarks, PointsOutsideTheImageOrCoincidentRefused) {
    FACECAP_REQUIRE_DATA("talking_face/points/franck_00000.pts");
    const ft::Landmarks real = ft::read_pts(data_dir() / "talking_face/points/franck_00000.pts");
    EXPECT_NO_THROW(ft::check_landmarks(real, "f.pts", 720, 576));
    auto refused = [](const ft::Landmarks& lm, const std::string& expect) {
        try {
            ft::check_landmarks(lm, "f.pts", 720, 576);
            ADD_FAILURE() << "accepted, expected " << expect;
        } catch (const ft::InputError& e) {
            EXPECT_TRUE(std::regex_search(e.what(), std::regex(expect))) << e.what();
        }
    };
    for (double v : {100000.0, 1e300, -1e300, -400.0, 1100.0}) {
        ft::Landmarks lm = real;
        lm.points[7].x() = v;
        refused(lm, "^f\\.pts: point 7 \\(.*\\) lies far outside the 720x576 image");
        lm = real;
        lm.points[30].y() = v;
        refused(lm, "^f\\.pts: point 30 .*far outside");
    }
    ft::Landmarks same = real;
    for (auto& p : same.points) p = Eigen::Vector2d(300.0, 200.0);
    refused(same, "^f\\.pts: the points are \\(nearly\\) coincident");
    same.points[3].x() += 0.5;
    refused(same, "coincident");
    // Also through the parser: a file with a point at 1e300 parses (finite), the check refuses it.
    std::string text = "version: 1\nn_points: 68\n{\n";
    for (int i = 0; i < 68; ++i) text += i == 5 ? "1e300 10\n" : std::to_string(100 + i) + " " + std::to_string(50 + 2 * i) + "\n";
    text += "}\n";
    const ft::Landmarks parsed = ft::parse_pts(text, "p.pts");
    EXPECT_THROW(ft::check_landmarks(parsed, "p.pts", 720, 576), ft::InputError);
}
