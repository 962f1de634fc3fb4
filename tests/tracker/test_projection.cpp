// Pinhole projection in the tracker's parameters (docs/model.md "Pinhole tracking"): the libm and the
// deterministic (fixed-path) versions against the plain camera-space formula, and the limit towards weak
// perspective.
#include <cmath>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/tracker.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

namespace {

class PinholeParams : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
        model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
        aus = ft::AuSelection::thesis_six(model);
    }
    ft::CandideModel model;
    ft::AuSelection aus;
};

// Random head in front of a random camera, 12-60 cm away.
struct RandomCase {
    ft::PinholeCamera cam;
    ft::HeadPose3d head;
    std::vector<double> alpha;
};

RandomCase random_case(std::mt19937& rng, int n_aus) {
    std::uniform_real_distribution<double> u(-1, 1);
    RandomCase c;
    c.cam = {250 + 500 * (u(rng) + 1), 0, 320 + 30 * u(rng), 240 + 30 * u(rng)};
    c.cam.fy = c.cam.fx * (1 + 0.05 * u(rng));
    c.head.rx = -30 + 20 * u(rng);
    c.head.ry = 40 * u(rng);
    c.head.rz = 10 * u(rng);
    c.head.mm_per_unit = 80 + 20 * (u(rng) + 1);
    c.head.t_mm = Eigen::Vector3d(20 * u(rng), 20 * u(rng), 360 + 240 * u(rng));
    for (int k = 0; k < n_aus; ++k) c.alpha.push_back(0.3 * u(rng));
    return c;
}

Eigen::VectorXd param_vector(const ft::Pose& pose, const std::vector<double>& alpha) {
    return ft::FaceParams{pose, alpha}.to_vector();
}

}  // namespace

// The tracker's parameters (scale = fx mm/Z, t = projected origin) give exactly the camera-space pinhole
// projection of the head they stand for; both the libm version and the deterministic twin of the fixed path.
TEST_F(PinholeParams, MatchCameraSpaceFormula) {
    std::mt19937 rng(5);
    const ft::ShapedModel plain(model, std::vector<double>{}, aus);
    double worst_params = 0, worst_det = 0;
    for (int i = 0; i < 200; ++i) {
        const RandomCase c = random_case(rng, aus.size());
        const Eigen::Matrix3Xd g = plain.deform(c.alpha);
        const Eigen::Matrix2Xd truth = ft::project_pinhole(g, c.head, c.cam);
        const ft::Pose pose = ft::pinhole_params(c.head, c.cam);
        const Eigen::Matrix2Xd a = ft::project_pinhole_params(g, pose, c.cam);
        Eigen::Matrix2Xd d(2, g.cols());
        ft::project_deterministic_pinhole(plain, param_vector(pose, c.alpha), c.cam, d);
        worst_params = std::max(worst_params, (a - truth).cwiseAbs().maxCoeff());
        worst_det = std::max(worst_det, (d - truth).cwiseAbs().maxCoeff());
        // Through a ShapedModel with the camera set (what both trackers use).
        ft::ShapedModel with_cam = plain;
        with_cam.set_camera(c.cam);
        Eigen::Matrix2Xd via(2, g.cols());
        ft::project_deterministic(with_cam, param_vector(pose, c.alpha), via);
        EXPECT_EQ(via, d);
        EXPECT_LT((with_cam.project({pose, c.alpha}) - a).cwiseAbs().maxCoeff(), 1e-12);
        // And back: the head pose of the parameters.
        const ft::HeadPose3d back = ft::pinhole_head_pose(pose, c.cam, c.head.mm_per_unit);
        EXPECT_LT((back.t_mm - c.head.t_mm).norm(), 1e-9);
    }
    std::printf(
        "pinhole in tracker parameters vs camera-space formula: libm %.3g px, deterministic %.3g px\n",
        worst_params, worst_det);
    EXPECT_LT(worst_params, 1e-9);
    EXPECT_LT(worst_det, 1e-9);
}

// Fixed scale and origin, focal length (and so distance) growing: the pinhole projection tends to weak
// perspective, the difference shrinking like 1/fx.
TEST_F(PinholeParams, TendsToWeakPerspectiveWithDistance) {
    const ft::ShapedModel plain(model, std::vector<double>{}, aus);
    const std::vector<double> alpha{0.2, -0.1, 0.1, 0.0, 0.1, -0.2};
    const ft::Pose pose{-20, 15, 4, 200, 330, 250};
    const Eigen::Matrix2Xd weak = ft::project_weak(plain.deform(alpha), pose);
    std::vector<double> diffs;
    for (double fx : {300.0, 3000.0, 30000.0, 300000.0, 3000000.0}) {
        const ft::PinholeCamera cam{fx, fx, 320, 240};
        Eigen::Matrix2Xd d(2, plain.vertex_count());
        ft::project_deterministic_pinhole(plain, param_vector(pose, alpha), cam, d);
        diffs.push_back((d - weak).cwiseAbs().maxCoeff());
        std::printf("fx %8.0f (Z = %.0f mm at 90 mm/unit): max |pinhole - weak| %.4g px\n", fx, fx * 90 / 200,
                    diffs.back());
    }
    EXPECT_GT(diffs[0], 10.0);  // at 13.5 cm perspective is far from weak
    EXPECT_LT(diffs[1], diffs[0] / 4);
    for (std::size_t i = 2; i < diffs.size(); ++i) {  // first order in 1/Z: a tenth per decade
        EXPECT_LT(diffs[i], diffs[i - 1] / 8);
        EXPECT_GT(diffs[i], diffs[i - 1] / 12);
    }
    EXPECT_LT(diffs.back(), 0.01);
}

TEST_F(PinholeParams, BehindTheCameraAndBadIntrinsics) {
    ft::ShapedModel shaped(model, std::vector<double>{}, aus);
    const ft::PinholeCamera cam{300, 300, 320, 240};
    // Scale 3000 at fx 300: Z = 9 mm for 90 mm per unit, most of the face is behind the camera plane.
    const ft::Pose pose{0, 0, 0, 3000, 320, 240};
    const std::vector<double> alpha(6, 0.0);
    const Eigen::Matrix2Xd a = ft::project_pinhole_params(shaped.deform(alpha), pose, cam);
    Eigen::Matrix2Xd d(2, shaped.vertex_count());
    ft::project_deterministic_pinhole(shaped, param_vector(pose, alpha), cam, d);
    int behind = 0;
    for (int i = 0; i < a.cols(); ++i) {
        const bool far_a = a(0, i) == ft::kBehindCameraPx && a(1, i) == ft::kBehindCameraPx;
        const bool far_d = d(0, i) == ft::kBehindCameraPx && d(1, i) == ft::kBehindCameraPx;
        EXPECT_EQ(far_a, far_d) << "vertex " << i;
        behind += far_a ? 1 : 0;
    }
    EXPECT_GT(behind, 0);
    EXPECT_LT(behind, a.cols());
    EXPECT_THROW(shaped.set_camera({0, 300, 320, 240}), std::invalid_argument);
    EXPECT_THROW(shaped.set_camera({300, -1, 320, 240}), std::invalid_argument);
    EXPECT_THROW(shaped.set_camera({300, 300, NAN, 240}), std::invalid_argument);
    EXPECT_EQ(shaped.camera(), nullptr);
}
