// Model equation and projection: rotation properties, conventions on the real mean face, GSA conversion.
#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/face_model.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

namespace {
const char* kWfm = "candide3/candide3.wfm";
// CANDIDE-3 vertices of points.yaml (subject's left/right).
constexpr int kLeftEyeOuter = 20, kLeftEyeInner = 23, kRightEyeInner = 56, kRightEyeOuter = 53;
constexpr int kNoseTip = 5, kChin = 10, kLeftMouthCorner = 31, kRightMouthCorner = 64;
}  // namespace

TEST(Rotation, OrthonormalProperOverManyAngles) {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> a(-180, 180);
    for (int i = 0; i < 1000; ++i) {
        const Eigen::Matrix3d r = ft::rotation_matrix(a(rng), a(rng), a(rng));
        EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
        EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    }
}

TEST(Rotation, ComposedAsRxRyRz) {
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> a(-90, 90);
    for (int i = 0; i < 100; ++i) {
        const double x = a(rng), y = a(rng), z = a(rng);
        const Eigen::Matrix3d composed =
            ft::rotation_matrix(x, 0, 0) * ft::rotation_matrix(0, y, 0) * ft::rotation_matrix(0, 0, z);
        EXPECT_LT((ft::rotation_matrix(x, y, z) - composed).norm(), 1e-12);
    }
    // Thesis matrices: Ry(90) takes +z to +x, Rx(90) takes +y to +z, Rz(90) takes +x to +y.
    EXPECT_LT((ft::rotation_matrix(0, 90, 0) * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-12);
    EXPECT_LT((ft::rotation_matrix(90, 0, 0) * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
    EXPECT_LT((ft::rotation_matrix(0, 0, 90) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(Rotation, MirrorIsProperAndFlipsY) {
    const Eigen::Matrix3d m = ft::mirror_matrix();
    EXPECT_DOUBLE_EQ(m.determinant(), 1.0);
    EXPECT_EQ(m * Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(1, -2, -3));
}

class MeanFace : public ::testing::Test {
protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA(kWfm);
        model = ft::CandideModel::load(data_dir() / kWfm);
    }
    Eigen::Matrix2Xd project(const ft::Pose& pose) const { return ft::project_weak(ft::deform_full(model, {}, {}), pose); }
    ft::CandideModel model;
};

TEST_F(MeanFace, FrontalIsUprightAndUnmirrored) {
    const Eigen::Matrix2Xd v = project({0, 0, 0, 150, 360, 288});
    // The subject's left eye appears on the image's right.
    EXPECT_GT(v(0, kLeftEyeOuter), v(0, kLeftEyeInner));
    EXPECT_GT(v(0, kLeftEyeInner), v(0, kRightEyeInner));
    EXPECT_GT(v(0, kRightEyeInner), v(0, kRightEyeOuter));
    EXPECT_GT(v(0, kLeftMouthCorner), v(0, kRightMouthCorner));
    // Upright: eyes above the nose tip, nose tip above the chin (image y grows downwards).
    EXPECT_LT(v(1, kLeftEyeOuter), v(1, kNoseTip));
    EXPECT_LT(v(1, kNoseTip), v(1, kChin));
    // Model origin at (tx, ty); symmetric pairs mirror about tx.
    EXPECT_NEAR(v(0, kLeftEyeOuter) - 360, 360 - v(0, kRightEyeOuter), 1e-9);
    EXPECT_NEAR(v(1, kLeftEyeOuter), v(1, kRightEyeOuter), 1e-9);
    // Scale is pixels per model unit.
    const double model_dx = model.vertices[kLeftEyeOuter].x() - model.vertices[kRightEyeOuter].x();
    EXPECT_NEAR(v(0, kLeftEyeOuter) - v(0, kRightEyeOuter), 150 * model_dx, 1e-9);
}

TEST_F(MeanFace, PositiveYawTurnsToSubjectsLeft) {
    for (double yaw : {10.0, 30.0, 60.0}) {
        const Eigen::Matrix2Xd v = project({0, yaw, 0, 150, 360, 288});
        const double eye_mid = 0.5 * (v(0, kLeftEyeOuter) + v(0, kRightEyeOuter));
        // The nose (closest to the camera) swings towards the subject's left = image right.
        EXPECT_GT(v(0, kNoseTip), eye_mid + 1.0) << yaw;
        const Eigen::Matrix2Xd w = project({0, -yaw, 0, 150, 360, 288});
        EXPECT_LT(w(0, kNoseTip), 0.5 * (w(0, kLeftEyeOuter) + w(0, kRightEyeOuter)) - 1.0) << yaw;
    }
}

TEST_F(MeanFace, PositivePitchIsChinDown) {
    const Eigen::Matrix2Xd up = project({0, 0, 0, 150, 360, 288});
    const Eigen::Matrix2Xd down = project({20, 0, 0, 150, 360, 288});
    // Looking down: the nose tip drops towards the mouth in the image.
    EXPECT_GT(down(1, kNoseTip) - down(1, kLeftEyeOuter), up(1, kNoseTip) - up(1, kLeftEyeOuter));
}

TEST_F(MeanFace, PositiveRollIsCounterClockwiseOnScreen) {
    const Eigen::Matrix2Xd v = project({0, 0, 15, 150, 360, 288});
    // The image-right eye (subject's left) rises: smaller y.
    EXPECT_LT(v(1, kLeftEyeOuter), v(1, kRightEyeOuter));
}

TEST_F(MeanFace, PinholeApproachesWeakPerspectiveFarAway) {
    const Eigen::Matrix3Xd g = ft::deform_full(model, {}, {});
    ft::PinholeCamera cam{800, 800, 360, 288};
    ft::HeadPose3d head;
    head.rx = 5, head.ry = -12, head.rz = 3;
    head.mm_per_unit = 90;
    head.t_mm = Eigen::Vector3d(0, 0, 1e6);
    const Eigen::Matrix2Xd p = ft::project_pinhole(g, head, cam);
    const double s = cam.fx * head.mm_per_unit / head.t_mm.z();
    const Eigen::Matrix2Xd w = ft::project_weak(g, {5, -12, 3, s, 360, 288});
    EXPECT_LT((p - w).cwiseAbs().maxCoeff(), 1e-4);
    // Close up (15 cm) perspective magnifies the nose relative to weak perspective at the origin's depth.
    head.t_mm = Eigen::Vector3d(0, 0, 150);
    head.rx = head.ry = head.rz = 0;
    const Eigen::Matrix2Xd near = ft::project_pinhole(g, head, cam);
    const Eigen::Matrix2Xd weak = ft::project_weak(g, {0, 0, 0, cam.fx * 90 / 150, 360, 288});
    EXPECT_GT(std::abs(near(1, kNoseTip) - 288), std::abs(weak(1, kNoseTip) - 288));
    head.t_mm = Eigen::Vector3d(0, 0, 10);
    EXPECT_THROW(ft::project_pinhole(g, head, cam), std::domain_error);
}

TEST_F(MeanFace, UnitsDisplaceTheirVertices) {
    const int jaw = model.animation_unit_index("AUV11");
    ASSERT_GE(jaw, 0);
    std::vector<double> alpha(model.animation_units.size(), 0.0);
    alpha[static_cast<std::size_t>(jaw)] = 0.5;
    const Eigen::Matrix3Xd g0 = ft::deform_full(model, {}, {});
    const Eigen::Matrix3Xd g1 = ft::deform_full(model, {}, alpha);
    EXPECT_NEAR(g1(1, 8) - g0(1, 8), 0.5 * -0.26, 1e-12);  // lower lip drops with the jaw
    EXPECT_NEAR((g1 - g0).col(0).norm(), 0.0, 1e-12);        // crown does not move
    std::vector<double> sigma(14, 0.0);
    sigma[0] = 1.0;  // head height raises vertex 0 by 0.2
    EXPECT_NEAR(ft::deform_full(model, sigma, {})(1, 0) - g0(1, 0), 0.2, 1e-12);
}

TEST_F(MeanFace, ShapedModelMatchesFullEquation) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    const ft::AuSelection sel = ft::AuSelection::thesis_six(model);
    std::vector<double> sigma(14);
    for (auto& s : sigma) s = u(rng);
    ft::ShapedModel shaped(model, sigma, sel);
    for (int trial = 0; trial < 50; ++trial) {
        ft::FaceParams p;
        p.pose = {20 * u(rng), 40 * u(rng), 10 * u(rng), 150 + 30 * u(rng), 360 + 50 * u(rng), 288 + 50 * u(rng)};
        for (int k = 0; k < 6; ++k) p.alpha.push_back(u(rng));
        const Eigen::Matrix2Xd a = shaped.project(p);
        const Eigen::Matrix2Xd b =
            ft::project_weak(ft::deform_full(model, sigma, ft::expand_alpha(model, sel, p.alpha)), p.pose);
        EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9);
        EXPECT_EQ(ft::FaceParams::from_vector(p.to_vector()).to_vector(), p.to_vector());
    }
}

TEST_F(MeanFace, ThesisSixAndSelectionParsing) {
    const ft::AuSelection sel = ft::AuSelection::thesis_six(model);
    EXPECT_EQ(sel.to_string(model), "AUV11,AUV2,AUV14,AUV0,AUV3,AUV5");
    EXPECT_EQ(sel.indices(), (std::vector<int>{1, 2, 4, 0, 3, 5}));
    EXPECT_EQ(ft::AuSelection::parse(model, "AUV6, AUV10").size(), 2);
    EXPECT_THROW(ft::AuSelection::parse(model, "AUV99"), std::invalid_argument);
    EXPECT_THROW(ft::AuSelection::parse(model, "AUV0,AUV0"), std::invalid_argument);
}

TEST_F(MeanFace, GsaConversionRoundTrip) {
    std::vector<double> sigma(14, 0.0), alpha(65, 0.0);
    sigma[3] = 0.25;
    alpha[1] = 0.5;
    const ft::Pose pose{1.5, -20, 3, 160, 350.25, 290.5};
    const ft::Gsa g = ft::to_gsa(model, pose, sigma, alpha);
    ft::Pose p2;
    std::vector<double> s2, a2;
    ft::from_gsa(model, g, "x.gsa", p2, s2, a2);
    EXPECT_EQ(p2.ry, -20);
    EXPECT_EQ(p2.scale, 160);
    EXPECT_EQ(s2, sigma);
    EXPECT_EQ(a2, alpha);
    ft::Gsa short_gsa = g;
    short_gsa.animation.resize(6);
    EXPECT_THROW(ft::from_gsa(model, short_gsa, "x.gsa", p2, s2, a2), ft::InputError);
}

TEST_F(MeanFace, FaceParamsFromGsaTakeThePoseAndTheSelectedUnits) {
    std::vector<double> sigma(model.shape_units.size(), 0.0), alpha(model.animation_units.size(), 0.0);
    for (std::size_t i = 0; i < alpha.size(); ++i) alpha[i] = 0.01 * static_cast<double>(i + 1);
    sigma[2] = 0.5;  // the person's shape: not a tracked parameter
    const ft::Pose pose{2.5, -12, 1, 140, 300.5, 280.25};
    const ft::AuSelection sel({4, 1, 9});
    const ft::FaceParams p = ft::face_params_from_gsa(model, sel, ft::to_gsa(model, pose, sigma, alpha), "y.gsa");
    EXPECT_EQ(p.pose.ry, -12);
    EXPECT_EQ(p.pose.tx, 300.5);
    ASSERT_EQ(p.alpha.size(), 3u);
    // In the selection's order, as float32 as the file holds them.
    EXPECT_EQ(p.alpha[0], static_cast<double>(static_cast<float>(alpha[4])));
    EXPECT_EQ(p.alpha[1], static_cast<double>(static_cast<float>(alpha[1])));
    EXPECT_EQ(p.alpha[2], static_cast<double>(static_cast<float>(alpha[9])));
    ft::Gsa no_units = ft::to_gsa(model, pose, sigma, alpha);
    no_units.animation.clear();
    try {
        (void)ft::face_params_from_gsa(model, sel, no_units, "y.gsa");
        ADD_FAILURE() << "a GSA without animation values was accepted";
    } catch (const ft::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("y.gsa"), std::string::npos) << e.what();
    }
}
