// Training on real Talking Face frames: the bundle, its file format and the premise of the gradient matrix.
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/error.hpp"
#include "test_data.hpp"
#include "tracker_fixture.hpp"

namespace ft = facecap::tracker;
using facecap::test::talking_face_training;

#define REQUIRE_TF() FACECAP_REQUIRE_DATA("talking_face/points/franck_00480.pts")

TEST(Training, ViewSummary) {
    REQUIRE_TF();
    const auto& b = talking_face_training().bundle;
    ASSERT_EQ(b.views.size(), 1u);
    const auto& v = b.views[0];
    EXPECT_EQ(v.images, 25);
    EXPECT_EQ(v.lut.width(), 64);
    EXPECT_EQ(v.lut.height(), 70);  // 77 rows less the 7-pixel top crop
    EXPECT_GE(v.texture.variance_explained, 0.9);
    EXPECT_LE(v.texture.mode_count(), 24);
    EXPECT_EQ(v.update.rows(), 12);
    EXPECT_EQ(v.update.cols(), v.lut.pixel_count());
    // U = -pinv(G): U G = -I.
    const Eigen::MatrixXd ug = (v.update.cast<double>() * v.gradient.cast<double>());
    EXPECT_LT((ug + Eigen::MatrixXd::Identity(12, 12)).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_TRUE(std::isfinite(v.condition));
}

// The premise of G (thesis 3.8): at its fitted parameters a training image has a smaller residual than when
// any single parameter is perturbed within the range G is estimated over (both signs). Pose parameters
// already at 5 and 10 steps; AUs, whose landmark fit is looser than their texture optimum by up to ~0.1
// (measured: a few images improve at -0.05 on AUV2/AUV0), at the full range of 20 steps.
TEST(Training, FittedParametersMinimiseTheResidual) {
    REQUIRE_TF();
    const auto& t = talking_face_training();
    const auto& view = t.bundle.views[0];
    int worse = 0, total = 0;
    for (const auto& s : t.samples) {
        ft::ShapedModel shaped(t.model, s.base, t.aus);
        const double e0 = ft::residual_energy(view, s.frame, shaped, s.params);
        const Eigen::VectorXd p0 = s.params.to_vector();
        for (int j = 0; j < p0.size(); ++j) {
            const std::vector<int> ks = j < 6 ? std::vector<int>{-10, -5, 5, 10} : std::vector<int>{-20, 20};
            for (int k : ks) {
                Eigen::VectorXd p = p0;
                p[j] += k * t.bundle.steps.step(j, p0);
                const double e = ft::residual_energy(view, s.frame, shaped, ft::FaceParams::from_vector(p));
                if (!(e > e0)) std::printf("%s: parameter %d, %+d steps: %.4g <= %.4g\n", s.name.c_str(), j, k, e, e0);
                worse += e > e0;
                ++total;
            }
        }
    }
    EXPECT_EQ(worse, total);
}

TEST(Training, BundleRoundTripIsExact) {
    REQUIRE_TF();
    const auto& b = talking_face_training().bundle;
    const std::vector<std::uint8_t> bytes = ft::serialize_bundle(b);
    const ft::ModelBundle back = ft::parse_bundle(bytes, "mem.fcm");
    EXPECT_EQ(ft::serialize_bundle(back), bytes);
    EXPECT_EQ(back.aus, b.aus);
    EXPECT_EQ(back.shape.sigma, b.shape.sigma);
    EXPECT_EQ(back.views[0].update, b.views[0].update);
    EXPECT_EQ(back.quantized[0].update.q, b.quantized[0].update.q);
    const auto dir = std::filesystem::temp_directory_path() / ("facecap_bundle_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    ft::save_bundle(dir / "m.fcm", b);
    EXPECT_EQ(ft::serialize_bundle(ft::load_bundle(dir / "m.fcm")), bytes);
    std::filesystem::remove_all(dir);
}

TEST(Training, DeterministicBytes) {
    REQUIRE_TF();
    const auto& t = talking_face_training();
    const ft::ModelBundle again =
        ft::train_bundle(t.wfm_text, t.aus.to_string(t.model), t.fit.shape, t.samples, facecap::test::talking_face_bundle_options());
    EXPECT_EQ(ft::serialize_bundle(again), ft::serialize_bundle(t.bundle));
}

TEST(Training, CorruptBundlesRefusedWithTheProblem) {
    REQUIRE_TF();
    const std::vector<std::uint8_t> good = ft::serialize_bundle(talking_face_training().bundle);
    auto expect_error = [&](std::vector<std::uint8_t> bad, const std::string& needle) {
        try {
            ft::parse_bundle(bad, "bad.fcm");
            ADD_FAILURE() << "accepted a bundle that should fail with: " << needle;
        } catch (const ft::InputError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
            EXPECT_EQ(e.file(), "bad.fcm");
        }
    };
    expect_error({}, "not a facecap model bundle");
    auto magic = good;
    magic[0] ^= 0xff;
    expect_error(magic, "bad magic");
    auto version = good;
    version[4] = 99;
    expect_error(version, "version 99 is not supported");
    expect_error(std::vector<std::uint8_t>(good.begin(), good.end() - 1), "truncated");
    std::mt19937 rng(11);
    for (int i = 0; i < 20; ++i) {
        auto flip = good;
        flip[20 + rng() % (flip.size() - 20)] ^= static_cast<std::uint8_t>(1 + rng() % 255);
        expect_error(flip, "CRC-32 mismatch");
    }
    // Truncations at many offsets: always an error, never a crash.
    for (std::size_t cut = 0; cut < good.size(); cut += good.size() / 97) {
        EXPECT_THROW(ft::parse_bundle(std::vector<std::uint8_t>(good.begin(), good.begin() + static_cast<long>(cut)), "cut.fcm"),
                     ft::InputError);
    }
}

TEST(Training, MissingBundleNamed) {
    try {
        ft::load_bundle("/nonexistent/x.fcm");
        FAIL();
    } catch (const ft::InputError& e) {
        EXPECT_EQ(std::string(e.what()), "/nonexistent/x.fcm: cannot open the model bundle");
    }
}
