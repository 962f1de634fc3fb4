// Barycentric lookup table: exact reconstruction, independent rasterisation, no holes, no double coverage.
#include <cmath>
#include <deque>
#include <vector>

#include <gtest/gtest.h>

#include "facecap/tracker/bary_lut.hpp"
#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/internal/raster.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

namespace {

struct Variant {
    const char* name;
    double yaw;
    ft::NormalizedFaceOptions options;
};

const Variant kVariants[] = {
    {"frontal_full", 0, {.crop_top = 0}},
    {"frontal_crop7", 0, {.crop_top = 7}},
    {"component", 0, {.crop_top = 7, .component_sensitive = true}},
    {"frontal_eyes", 0, {.crop_top = 7, .fill_eye_openings = true}},
    {"yaw_p45", 45, {}},
    {"yaw_m45", -45, {}},
    {"yaw_p90", 90, {}},
};

class Lut : public ::testing::TestWithParam<Variant> {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
        model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
        face = ft::NormalizedFace::view(model, GetParam().yaw, GetParam().options);
        lut = ft::BaryLut::build(face);
    }
    ft::CandideModel model;
    ft::NormalizedFace face;
    ft::BaryLut lut;
};

// Double-precision point-in-triangle with a tolerance: an independent rasterisation of the union.
bool inside_any(const ft::NormalizedFace& f, double x, double y, double eps) {
    const auto& v = f.vertices();
    for (const auto& t : f.triangles()) {
        const double ax = v(0, t[0]), ay = v(1, t[0]), bx = v(0, t[1]), by = v(1, t[1]), cx = v(0, t[2]),
                     cy = v(1, t[2]);
        const double d = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        if (d == 0) continue;
        const double w0 = ((cx - bx) * (y - by) - (cy - by) * (x - bx)) / d;
        const double w1 = ((ax - cx) * (y - cy) - (ay - cy) * (x - cx)) / d;
        if (w0 >= -eps && w1 >= -eps && 1 - w0 - w1 >= -eps) return true;
    }
    return false;
}

}  // namespace

TEST_P(Lut, WeightsReconstructEveryPixelCentre) {
    ASSERT_EQ(lut.pixel_count(), face.pixel_count());
    ASSERT_GT(lut.pixel_count(), 500);
    double worst = 0;
    const auto& v = face.vertices();
    for (int i = 0; i < lut.pixel_count(); ++i) {
        const auto& t = lut.triangles()[lut.pixel_triangle()[static_cast<std::size_t>(i)]].vertices;
        const auto& w = lut.pixel_weights()[static_cast<std::size_t>(i)];
        EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
        for (double wk : w) {
            EXPECT_GE(wk, -1e-12);
            EXPECT_LE(wk, 1 + 1e-12);
        }
        const Eigen::Vector2d p = w[0] * v.col(t[0]) + w[1] * v.col(t[1]) + w[2] * v.col(t[2]);
        const auto xy = lut.pixel_xy()[static_cast<std::size_t>(i)];
        worst = std::max(worst, (p - Eigen::Vector2d(xy[0], xy[1])).norm());
    }
    EXPECT_LT(worst, 1e-6);
    RecordProperty("max_reconstruction_error_px", std::to_string(worst));
}

TEST_P(Lut, FixedPointSpanWeightsMatchTheExactOnes) {
    // Q2.30 weights at a span's first pixel plus k steps of gx reproduce the double weights of every pixel.
    double worst = 0;
    for (const auto& s : lut.spans()) {
        const auto& tri = lut.triangles()[s.triangle];
        EXPECT_EQ(tri.gx_q30[0] + tri.gx_q30[1] + tri.gx_q30[2], 0);
        for (int k = 0; k < s.length; ++k) {
            const auto& w = lut.pixel_weights()[static_cast<std::size_t>(s.first_pixel + k)];
            const double w0 = (s.w0_q30 + static_cast<double>(k) * tri.gx_q30[0]) / ft::kLutWeightOne;
            const double w1 = (s.w1_q30 + static_cast<double>(k) * tri.gx_q30[1]) / ft::kLutWeightOne;
            worst = std::max({worst, std::abs(w0 - w[0]), std::abs(w1 - w[1])});
        }
    }
    EXPECT_LT(worst, 1e-7);
}

TEST_P(Lut, SpansAreRowMajorAndCoverEachPixelOnce) {
    int next = 0, prev_y = -1, prev_end = -1;
    for (const auto& s : lut.spans()) {
        ASSERT_EQ(s.first_pixel, next);
        ASSERT_GT(s.length, 0);
        ASSERT_TRUE(s.y > prev_y || (s.y == prev_y && s.x_begin >= prev_end));
        for (int k = 0; k < s.length; ++k) {
            const auto xy = lut.pixel_xy()[static_cast<std::size_t>(next + k)];
            ASSERT_EQ(xy[0], s.x_begin + k);
            ASSERT_EQ(xy[1], s.y);
            ASSERT_EQ(lut.pixel_triangle()[static_cast<std::size_t>(next + k)], s.triangle);
            ASSERT_EQ(face.owner().at<std::int16_t>(s.y, s.x_begin + k), s.triangle);
        }
        next += s.length;
        prev_y = s.y;
        prev_end = s.x_begin + s.length;
    }
    EXPECT_EQ(next, lut.pixel_count());
}

TEST_P(Lut, MaskCountEqualsAnIndependentRasterisation) {
    // Pixels inside the union of the used triangles, by a tolerant double test, versus the LUT's mask.
    int independent = 0, boundary = 0;
    for (int y = 0; y < face.height(); ++y)
        for (int x = 0; x < face.width(); ++x) {
            const bool in = inside_any(face, x, y, 1e-9);
            independent += in;
            const bool strict = inside_any(face, x, y, -1e-9);
            if (strict) {
                EXPECT_GE(face.owner().at<std::int16_t>(y, x), 0) << "hole at " << x << "," << y;
            }
            if (!in) {
                EXPECT_LT(face.owner().at<std::int16_t>(y, x), 0) << "outside pixel " << x << "," << y;
            }
            boundary += in && !strict;
        }
    EXPECT_EQ(independent, lut.pixel_count()) << boundary << " pixel centres lie on an edge";
}

// Frontal models only: views overlap by design and resolve it by depth (NormFace.ViewOwnerIsTheNearestFace).
class FlatLut : public Lut {};

TEST_P(FlatLut, NoPixelIsCoveredTwice) {
    // The top-left rule splits shared edges and vertices: over all triangles, each pixel is rasterised at
    // most once, and the sum equals the mask.
    cv::Mat count(face.height(), face.width(), CV_32SC1, cv::Scalar(0));
    int skin_pixels = 0;
    for (int i = 0; i < lut.pixel_count(); ++i)
        skin_pixels += !face.is_overlay(lut.pixel_triangle()[static_cast<std::size_t>(i)]);
    for (int k = 0; k < face.triangle_count(); ++k) {
        if (face.is_overlay(k)) continue;  // the eyeball layer overlaps the eyelids by design
        const auto& t = face.triangles()[static_cast<std::size_t>(k)];
        ft::internal::RasterTriangle rt{};
        for (int i = 0; i < 3; ++i) {
            rt.x[i] = ft::internal::to_q16(face.vertices()(0, t[static_cast<std::size_t>(i)]));
            rt.y[i] = ft::internal::to_q16(face.vertices()(1, t[static_cast<std::size_t>(i)]));
        }
        ft::internal::rasterize(
            rt, face.width(), face.height(),
            [&](int x, int y, std::int64_t, std::int64_t, std::int64_t) { ++count.at<int>(y, x); });
    }
    double maxc;
    cv::minMaxLoc(count, nullptr, &maxc);
    EXPECT_EQ(maxc, 1);
    EXPECT_EQ(cv::countNonZero(count), skin_pixels);
}

TEST_P(Lut, MaskHasNoHolesExceptRemovedSurfaces) {
    // Flood fill the background from the border: every non-mask pixel must be reached, unless it lies in a
    // surface removed on purpose (Table 5.1) or hidden at a view.
    cv::Mat reached(face.height(), face.width(), CV_8UC1, cv::Scalar(0));
    std::deque<std::pair<int, int>> q;
    auto push = [&](int x, int y) {
        if (x < 0 || y < 0 || x >= face.width() || y >= face.height()) return;
        if (reached.at<std::uint8_t>(y, x) || face.owner().at<std::int16_t>(y, x) >= 0) return;
        reached.at<std::uint8_t>(y, x) = 1;
        q.emplace_back(x, y);
    };
    for (int x = 0; x < face.width(); ++x) push(x, 0), push(x, face.height() - 1);
    for (int y = 0; y < face.height(); ++y) push(0, y), push(face.width() - 1, y);
    while (!q.empty()) {
        auto [x, y] = q.front();
        q.pop_front();
        push(x + 1, y), push(x - 1, y), push(x, y + 1), push(x, y - 1);
    }
    // The eye openings are covered only by the eyeball layer (overlay faces).
    const auto& v = face.vertices();
    auto in_overlay_face = [&](int x, int y) {
        for (int f : face.overlay_faces()) {
            const auto& t = model.faces[static_cast<std::size_t>(f)];
            const Eigen::Vector2d a = v.col(t[0]), b = v.col(t[1]), c = v.col(t[2]), p(x, y);
            const double d = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
            const double w0 = ((c - b).x() * (p - b).y() - (c - b).y() * (p - b).x()) / d;
            const double w1 = ((a - c).x() * (p - c).y() - (a - c).y() * (p - c).x()) / d;
            if (w0 >= -1e-9 && w1 >= -1e-9 && 1 - w0 - w1 >= -1e-9) return true;
        }
        return false;
    };
    int holes = 0, eye_holes = 0;
    for (int y = 0; y < face.height(); ++y)
        for (int x = 0; x < face.width(); ++x)
            if (face.owner().at<std::int16_t>(y, x) < 0 && !reached.at<std::uint8_t>(y, x)) {
                ++holes;
                eye_holes += in_overlay_face(x, y);
            }
    if (GetParam().options.component_sensitive) {
        EXPECT_GT(holes - eye_holes, 50) << "Table 5.1 cuts the face into components";
    } else if (GetParam().options.fill_eye_openings) {
        EXPECT_EQ(holes, 0);
    } else if (GetParam().yaw == 0) {
        EXPECT_EQ(holes, eye_holes) << "only the eye openings may be holes";
        EXPECT_GT(eye_holes, 40);
    } else {
        EXPECT_LT(holes - eye_holes, 0.01 * lut.pixel_count());
    }
    RecordProperty("holes", holes);
    RecordProperty("eye_holes", eye_holes);
}

INSTANTIATE_TEST_SUITE_P(Models, FlatLut, ::testing::ValuesIn(kVariants, kVariants + 4),
                         [](const ::testing::TestParamInfo<Variant>& param_info) {
                             return std::string(param_info.param.name);
                         });
INSTANTIATE_TEST_SUITE_P(Models, Lut, ::testing::ValuesIn(kVariants),
                         [](const ::testing::TestParamInfo<Variant>& param_info) {
                             std::string n = param_info.param.name;
                             for (char& c : n)
                                 if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                             return n;
                         });
