// Normalised face models: Table 3.2 placement in our convention, crop, eyeball-layer rule, components, views.
#include <algorithm>
#include <set>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/normalized_face.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

namespace {

class NormFace : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("candide3/candide3.wfm");
        model = ft::CandideModel::load(data_dir() / "candide3/candide3.wfm");
    }
    ft::CandideModel model;
};

std::set<int> used_vertices(const ft::NormalizedFace& f) {
    std::set<int> s;
    for (const auto& t : f.triangles()) s.insert(t.begin(), t.end());
    return s;
}

bool contains(const std::vector<int>& v, int x) {
    return std::find(v.begin(), v.end(), x) != v.end();
}

}  // namespace

TEST_F(NormFace, FrontalReproducesTable32InOurConvention) {
    const auto f = ft::NormalizedFace::frontal(model, {.crop_top = 0});
    EXPECT_EQ(f.width(), 64);
    EXPECT_EQ(f.height(), 77);
    const auto& v = f.vertices();
    // Thesis: vertex 14 is leftmost, 13 topmost after its 180-degree z rotation. Unmirrored, the leftmost is
    // 14's mirror twin 47 and the rightmost is 14; 13 (and its twin 46) stay topmost.
    double xmin = 1e9, xmax = -1e9, ymin = 1e9;
    int ixmin = -1, ixmax = -1;
    for (int i : used_vertices(f)) {
        if (v(0, i) < xmin) {
            xmin = v(0, i);
            ixmin = i;
        }
        if (v(0, i) > xmax) {
            xmax = v(0, i);
            ixmax = i;
        }
        ymin = std::min(ymin, v(1, i));
    }
    EXPECT_EQ(ixmin, 47);
    EXPECT_EQ(ixmax, 14);
    EXPECT_NEAR(xmin, 0.61, 1e-4);  // Table 3.2: 32.11 - 50 * 0.61 = 1.61 (1-based) = 0.61 (0-based)
    EXPECT_NEAR(v(1, 13), 0.626, 1e-4);
    EXPECT_NEAR(ymin, 0.626, 1e-4);
    // The centre line x = 0 lands on column 31.11 as in the thesis; y = 0 on row 31.926.
    EXPECT_NEAR(v(0, 0), 31.11, 1e-4);
    EXPECT_NEAR(v(1, 3) + 50 * model.vertices[3].y(), 31.926, 1e-4);
    // Not mirrored: the subject's left eye (20) is on the image's right of the right eye (53); forehead on
    // top.
    EXPECT_GT(v(0, 20), v(0, 53));
    EXPECT_LT(v(1, 20), v(1, 10));
    // Scale 50 px per model unit.
    EXPECT_NEAR(v(0, 20) - v(0, 53), 50 * (model.vertices[20].x() - model.vertices[53].x()), 1e-4);
}

TEST_F(NormFace, HairSurfacesOfTable32AreRemoved) {
    const auto hair = ft::hair_faces(model);
    EXPECT_EQ(hair.size(), 12u);
    const auto f = ft::NormalizedFace::frontal(model);
    for (int h : hair) EXPECT_FALSE(contains(f.faces(), h)) << "face " << h;
    EXPECT_TRUE(contains(hair, 0));  // (0 11 1) is the file's first face
}

TEST_F(NormFace, OverlapRuleDropsExactlyTheEyeballAndIrisSurfaces) {
    // Rule: a face whose 2D interior overlaps an earlier face of the file in the frontal projection is left
    // out. On CANDIDE-3.1.6 that must be exactly the faces using the iris/eyeball vertices 67-74 (appended
    // in 3.1.4).
    const auto dropped = ft::overlapping_faces(model);
    std::vector<int> eyeball;
    for (int k = 0; k < model.face_count(); ++k) {
        const auto& t = model.faces[static_cast<std::size_t>(k)];
        if (std::any_of(t.begin(), t.end(), [](int i) { return i >= 67 && i <= 74; })) eyeball.push_back(k);
    }
    EXPECT_EQ(dropped, eyeball);
    EXPECT_EQ(dropped.size(), 28u);
    const auto f = ft::NormalizedFace::frontal(model);
    EXPECT_EQ(f.overlay_faces(), dropped);
    for (int d : dropped) EXPECT_FALSE(contains(f.faces(), d));
    // Everything else (but the hair surfaces) is used in the frontal model: no face is culled at yaw 0.
    EXPECT_EQ(f.triangle_count(), model.face_count() - 28 - 12);
}

TEST_F(NormFace, CropRemovesRowsAndKeepsPixelCoordinatesConsistent) {
    const auto full = ft::NormalizedFace::frontal(model, {.crop_top = 0});
    const auto crop = ft::NormalizedFace::frontal(model, {.crop_top = 7});
    EXPECT_EQ(crop.width(), 64);
    EXPECT_EQ(crop.height(), 70);
    EXPECT_EQ(crop.options().crop_top, 7);
    EXPECT_LT((crop.vertices().row(0) - full.vertices().row(0)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((crop.vertices().row(1).array() - (full.vertices().row(1).array() - 7)).abs().maxCoeff(),
              1e-12);
    // The cropped image is rows 7.. of the full one, pixel for pixel (same faces where both have them).
    int same = 0;
    for (int y = 0; y < crop.height(); ++y)
        for (int x = 0; x < crop.width(); ++x) {
            const int a = crop.owner().at<std::int16_t>(y, x), b = full.owner().at<std::int16_t>(y + 7, x);
            ASSERT_EQ(a < 0, b < 0) << x << "," << y;
            if (a >= 0) {
                ASSERT_EQ(crop.faces()[static_cast<std::size_t>(a)],
                          full.faces()[static_cast<std::size_t>(b)]);
                ++same;
            }
        }
    EXPECT_EQ(same, crop.pixel_count());
    EXPECT_LT(crop.pixel_count(), full.pixel_count());
    // Faces entirely above row 0 of the cropped image are not in its list.
    EXPECT_LT(crop.triangle_count(), full.triangle_count() + 1);
    for (const auto& t : crop.triangles())
        EXPECT_TRUE(crop.vertices()(1, t[0]) >= 0 || crop.vertices()(1, t[1]) >= 0 ||
                    crop.vertices()(1, t[2]) >= 0);
}

TEST_F(NormFace, ComponentSensitiveRemovesTable51) {
    const auto plain = ft::NormalizedFace::frontal(model);
    const auto comp = ft::NormalizedFace::frontal(model, {.component_sensitive = true});
    const auto removed = ft::component_faces(model);
    EXPECT_EQ(removed.size(), 42u);
    for (int r : removed) EXPECT_FALSE(contains(comp.faces(), r));
    // Same placement and size as the plain model, fewer pixels; every component pixel has the plain model's
    // face.
    EXPECT_EQ(comp.width(), plain.width());
    EXPECT_EQ(comp.height(), plain.height());
    EXPECT_LT((comp.vertices() - plain.vertices()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT(comp.pixel_count(), plain.pixel_count() * 0.9);
    for (int y = 0; y < comp.height(); ++y)
        for (int x = 0; x < comp.width(); ++x) {
            const int a = comp.owner().at<std::int16_t>(y, x);
            if (a < 0) continue;
            const int b = plain.owner().at<std::int16_t>(y, x);
            ASSERT_GE(b, 0);
            ASSERT_EQ(comp.faces()[static_cast<std::size_t>(a)], plain.faces()[static_cast<std::size_t>(b)]);
        }
}

TEST_F(NormFace, TrianglesArePositivelyOriented) {
    for (double yaw : {0.0, 45.0, -45.0, 90.0}) {
        const auto f = ft::NormalizedFace::view(model, yaw);
        const auto& v = f.vertices();
        for (const auto& t : f.triangles()) {
            const Eigen::Vector2d a = v.col(t[0]), b = v.col(t[1]), c = v.col(t[2]);
            const double area2 = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
            EXPECT_GT(area2, 0) << "yaw " << yaw;
        }
    }
}

TEST_F(NormFace, ViewsDropBackFacingAndForeshortenedFaces) {
    const auto frontal = ft::NormalizedFace::frontal(model);
    const auto v0 = ft::NormalizedFace::view(model, 0.0);
    EXPECT_EQ(v0.faces(), frontal.faces());
    EXPECT_EQ(v0.pixel_count(), frontal.pixel_count());
    for (double yaw : {45.0, -45.0, 90.0, -90.0}) {
        const auto f = ft::NormalizedFace::view(model, yaw);
        EXPECT_LT(f.triangle_count(), frontal.triangle_count()) << yaw;
        EXPECT_GT(f.pixel_count(), 500) << yaw;
        // Independent check of every kept face's facing from the rotated 3D mean shape.
        const Eigen::Matrix3d r = ft::rotation_matrix(0, yaw, 0);
        for (const auto& t : f.triangles()) {
            const Eigen::Vector3d a = model.vertices[static_cast<std::size_t>(t[0])],
                                  b = model.vertices[static_cast<std::size_t>(t[1])],
                                  c = model.vertices[static_cast<std::size_t>(t[2])];
            Eigen::Vector3d n = (b - a).cross(c - a);
            if (n.z() < 0) n = -n;  // outward = towards the viewer in the frontal shape
            EXPECT_GE((r * n).z() / n.norm(), 0.2 - 1e-12) << "yaw " << yaw;
        }
    }
    // Turning to the subject's left (+yaw) shows the right cheek: the subject's right outer eye corner (53)
    // keeps its faces, the left one (20) loses some of them.
    const auto left = ft::NormalizedFace::view(model, 45.0);
    auto faces_at = [&](const ft::NormalizedFace& f, int vertex) {
        int n = 0;
        for (const auto& t : f.triangles()) n += std::count(t.begin(), t.end(), vertex) > 0;
        return n;
    };
    EXPECT_GT(faces_at(left, 53), faces_at(left, 20));
    // Views of opposite yaw are near mirror images: pixel counts within 3 %.
    const auto right = ft::NormalizedFace::view(model, -45.0);
    EXPECT_NEAR(left.pixel_count(), right.pixel_count(), 0.03 * left.pixel_count());
    EXPECT_EQ(left.triangle_count(), right.triangle_count());
}

TEST_F(NormFace, ViewOwnerIsTheNearestFace) {
    // At 45 degrees front faces still overlap (the nose in front of the cheek); each pixel goes to the
    // nearest.
    const auto f = ft::NormalizedFace::view(model, 45.0);
    const auto& v = f.vertices();
    int contested = 0;
    for (int y = 0; y < f.height(); ++y)
        for (int x = 0; x < f.width(); ++x) {
            const int own = f.owner().at<std::int16_t>(y, x);
            double best = 1e300;
            int best_k = -1;
            for (int k = 0; k < f.triangle_count(); ++k) {
                const auto& t = f.triangles()[static_cast<std::size_t>(k)];
                const Eigen::Vector2d a = v.col(t[0]), b = v.col(t[1]), c = v.col(t[2]), p(x, y);
                const double d = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
                const double w0 = ((c - b).x() * (p - b).y() - (c - b).y() * (p - b).x()) / d;
                const double w1 = ((a - c).x() * (p - c).y() - (a - c).y() * (p - c).x()) / d;
                const double w2 = 1 - w0 - w1;
                if (w0 < 1e-9 || w1 < 1e-9 || w2 < 1e-9) continue;  // strictly inside only
                const double z = w0 * f.depth()[t[0]] + w1 * f.depth()[t[1]] + w2 * f.depth()[t[2]];
                if (best_k >= 0) ++contested;
                if (z < best) {
                    best = z;
                    best_k = k;
                }
            }
            if (best_k >= 0) {
                EXPECT_EQ(own, best_k) << x << "," << y;
            }
        }
    EXPECT_GT(contested, 0) << "expected overlapping front faces at 45 degrees";
}

TEST_F(NormFace, BadOptionsAndModelsAreRejected) {
    EXPECT_THROW(ft::NormalizedFace::view(model, 120.0), std::invalid_argument);
    EXPECT_THROW(ft::NormalizedFace::frontal(model, {.crop_top = 80}), std::invalid_argument);
    EXPECT_THROW(ft::NormalizedFace::frontal(model, {.crop_top = -1}), std::invalid_argument);
    ft::CandideModel broken = model;
    broken.faces.erase(broken.faces.begin());  // (0 11 1) of Table 3.2
    try {
        ft::NormalizedFace::frontal(broken);
        FAIL() << "expected an error";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("(0 11 1)"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("Table 3.2"), std::string::npos) << e.what();
    }
}
