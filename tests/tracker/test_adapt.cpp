// Landmark fitting on real data: Talking Face (one person) and IMM (many people, frontal and turned).
#include <cstdio>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "facecap/tracker/adapt.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

namespace {

std::vector<ft::Landmarks> talking_face_points(int start, int stop, int step) {
    std::vector<ft::Landmarks> out;
    for (int i = start; i < stop; i += step) {
        char name[64];
        std::snprintf(name, sizeof name, "talking_face/points/franck_%05d.pts", i);
        out.push_back(ft::read_pts(data_dir() / name));
    }
    return out;
}

double mean_error(const ft::CandideModel& model, const ft::PersonFit& fit, const ft::AuSelection& aus,
                  const std::vector<ft::Landmarks>& lms, double* worst = nullptr) {
    double sum = 0, mx = 0;
    for (std::size_t i = 0; i < lms.size(); ++i) {
        const Eigen::Matrix2Xd v = ft::fitted_vertices(model, fit.shape, aus, fit.images[i]);
        const double e = ft::score_frame(&v, lms[i]).error;
        sum += e;
        mx = std::max(mx, e);
    }
    if (worst) *worst = mx;
    return sum / static_cast<double>(lms.size());
}

}  // namespace

TEST(Adapt, TalkingFaceTrainingFramesFitClosely) {
    FACECAP_REQUIRE_DATA("talking_face/points/franck_00000.pts");
    const auto model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    const auto lms = talking_face_points(0, 500, 20);
    ft::AdaptOptions opt;
    opt.aus = ft::AuSelection::thesis_six(model);
    const ft::PersonFit fit = ft::adapt_person(model, lms, opt);
    double worst = 0;
    const double mean = mean_error(model, fit, opt.aus, lms, &worst);
    std::printf("talking face 0:500:20: mean %.4f max %.4f\n", mean, worst);
    EXPECT_LE(mean, 0.02);
    EXPECT_LE(worst, 0.02);
    // Plausible poses: the actor faces the camera, roughly 160 px between the outer eye corners.
    for (const auto& f : fit.images) {
        EXPECT_LT(std::abs(f.pose.ry), 25.0);
        EXPECT_LT(std::abs(f.pose.rz), 15.0);
    }
}

TEST(Adapt, HeadPoseEstimateSignOfYawOnImm) {
    FACECAP_REQUIRE_DATA("imm_face_db/01-3m.asf");
    const auto model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    int right = 0, left = 0, n = 0;
    for (const auto& e : std::filesystem::directory_iterator(data_dir() / "imm_face_db")) {
        const std::string stem = e.path().stem().string();
        if (e.path().extension() != ".asf" || stem.size() < 4) continue;
        const char type = stem[3];
        if (type != '3' && type != '4') continue;
        const auto lm = ft::read_asf(e.path(), 640, 480);
        // Type 3 is turned to the person's right (-yaw), type 4 to their left (+yaw): the head-pose
        // estimate of 4.2.3 gets the sign right almost always, the fit always, at about 30 degrees.
        const ft::Pose p = ft::estimate_head_pose(model, lm);
        if (type == '3') right += p.ry < 0;
        if (type == '4') left += p.ry > 0;
        ft::AdaptOptions opt;
        opt.aus = ft::AuSelection::thesis_six(model);
        ft::PersonShape mean_shape{std::vector<double>(14, 0.0), std::vector<double>(3, 0.0)};
        const ft::ImageFit f = ft::fit_image(model, mean_shape, lm, opt);
        if (type == '3') {
            EXPECT_LT(f.pose.ry, -10.0) << stem;
        } else {
            EXPECT_GT(f.pose.ry, 10.0) << stem;
        }
        ++n;
    }
    ASSERT_GT(n, 50);
    EXPECT_GE(right + left, n * 9 / 10) << right << "+" << left << " of " << n;
}
