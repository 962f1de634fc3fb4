// Normalised face models: surface selection (hair, components, eyeball layer, view culling), projection,
// raster.
#include "facecap/tracker/normalized_face.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/internal/raster.hpp"

namespace facecap::tracker {

namespace {

// Thesis Table 3.2: the twelve surfaces removed because of hair.
constexpr int kHairTriples[][3] = {{0, 34, 1},   {44, 0, 34},  {0, 11, 1},  {45, 44, 34},
                                   {1, 11, 12},  {45, 46, 34}, {1, 12, 13}, {47, 45, 46},
                                   {12, 13, 14}, {1, 13, 2},   {1, 2, 34},  {2, 46, 34}};
// Thesis Table 5.1: surfaces removed between the components.
constexpr int kComponentTriples[][3] = {
    // left eye and eyebrow
    {15, 19, 18},
    {15, 19, 95},
    {18, 17, 19},
    {19, 17, 103},
    {15, 95, 20},
    {17, 23, 103},
    // right eye and eyebrow
    {50, 56, 104},
    {50, 104, 52},
    {50, 51, 52},
    {51, 52, 48},
    {52, 48, 96},
    {48, 96, 53},
    // nose and upper lip
    {31, 26, 79},
    {26, 79, 33},
    {26, 111, 33},
    {111, 33, 6},
    {33, 6, 7},
    {6, 7, 66},
    {112, 6, 66},
    {66, 112, 59},
    {66, 80, 59},
    {80, 59, 64},
    // lower lip and chin
    {9, 85, 8},
    {9, 86, 8},
    {31, 85, 32},
    {32, 85, 9},
    {32, 9, 10},
    {9, 10, 65},
    {65, 9, 86},
    {65, 86, 64},
    // forehead and eyebrow
    {29, 15, 14},
    {15, 14, 13},
    {15, 16, 13},
    {16, 13, 2},
    {16, 17, 2},
    {17, 3, 2},
    {3, 2, 50},
    {2, 50, 49},
    {2, 46, 49},
    {49, 48, 46},
    {46, 47, 48},
    {48, 47, 62}};

template <std::size_t N>
std::vector<int> find_faces(const CandideModel& model, const int (&triples)[N][3], const char* table) {
    std::vector<int> out;
    for (const auto& t : triples) {
        const std::multiset<int> want{t[0], t[1], t[2]};
        int found = -1;
        for (int f = 0; f < model.face_count(); ++f) {
            const Triangle& tri = model.faces[static_cast<std::size_t>(f)];
            if (std::multiset<int>{tri[0], tri[1], tri[2]} == want) {
                found = f;
                break;
            }
        }
        if (found < 0)
            throw std::invalid_argument(std::string("the model has no face (") + std::to_string(t[0]) + " " +
                                        std::to_string(t[1]) + " " + std::to_string(t[2]) + ") of thesis " +
                                        table);
        out.push_back(found);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

using Vec2 = Eigen::Vector2d;

// Interiors of two triangles overlap (separating-axis test; touching along an edge or at a vertex is not).
bool interiors_overlap(const std::array<Vec2, 3>& a, const std::array<Vec2, 3>& b, double tol) {
    for (const auto* tri : {&a, &b}) {
        for (int k = 0; k < 3; ++k) {
            const Vec2 e =
                (*tri)[static_cast<std::size_t>((k + 1) % 3)] - (*tri)[static_cast<std::size_t>(k)];
            const double len = e.norm();
            if (len <= 0) continue;
            const Vec2 n(-e.y() / len, e.x() / len);
            double amin = std::numeric_limits<double>::infinity(), amax = -amin, bmin = amin, bmax = -amin;
            for (const Vec2& p : a) amin = std::min(amin, n.dot(p)), amax = std::max(amax, n.dot(p));
            for (const Vec2& p : b) bmin = std::min(bmin, n.dot(p)), bmax = std::max(bmax, n.dot(p));
            if (amax <= bmin + tol || bmax <= amin + tol) return false;
        }
    }
    return true;
}

Eigen::Matrix3Xd mean_shape(const CandideModel& model) {
    Eigen::Matrix3Xd g(3, model.vertex_count());
    for (int i = 0; i < model.vertex_count(); ++i) g.col(i) = model.vertices[static_cast<std::size_t>(i)];
    return g;
}

bool valid_face(const CandideModel& model, const Triangle& t) {
    for (int v : t)
        if (v < 0 || v >= model.vertex_count()) return false;
    return t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
}

}  // namespace

std::vector<int> hair_faces(const CandideModel& model) {
    return find_faces(model, kHairTriples, "Table 3.2");
}
std::vector<int> component_faces(const CandideModel& model) {
    return find_faces(model, kComponentTriples, "Table 5.1");
}

std::vector<int> overlapping_faces(const CandideModel& model) {
    // Frontal projection in normalised-face pixels (translation does not matter for overlap).
    const Eigen::Matrix3Xd g = mean_shape(model);
    auto px = [&](int v) {
        return Vec2(NormalizedFace::kScale * g(0, v), -NormalizedFace::kScale * g(1, v));
    };
    std::vector<std::array<Vec2, 3>> kept;
    std::vector<int> dropped;
    for (int f = 0; f < model.face_count(); ++f) {
        const Triangle& t = model.faces[static_cast<std::size_t>(f)];
        if (!valid_face(model, t)) continue;
        const std::array<Vec2, 3> tri{px(t[0]), px(t[1]), px(t[2])};
        bool overlaps = false;
        for (const auto& k : kept)
            if (interiors_overlap(tri, k, 1e-6)) {
                overlaps = true;
                break;
            }
        if (overlaps)
            dropped.push_back(f);
        else
            kept.push_back(tri);
    }
    return dropped;
}

NormalizedFace NormalizedFace::frontal(const CandideModel& model, const NormalizedFaceOptions& options) {
    return build(model, 0.0, options);
}

NormalizedFace NormalizedFace::view(const CandideModel& model, double yaw_deg,
                                    const NormalizedFaceOptions& options) {
    if (!(yaw_deg >= -90.0 && yaw_deg <= 90.0))
        throw std::invalid_argument("view yaw must lie in [-90, 90] degrees, got " + std::to_string(yaw_deg));
    return build(model, yaw_deg, options);
}

cv::Mat NormalizedFace::mask() const {
    cv::Mat m(owner_.size(), CV_8UC1);
    for (int y = 0; y < owner_.rows; ++y)
        for (int x = 0; x < owner_.cols; ++x)
            m.at<std::uint8_t>(y, x) = owner_.at<std::int16_t>(y, x) >= 0 ? 255 : 0;
    return m;
}

NormalizedFace NormalizedFace::build(const CandideModel& model, double yaw_deg,
                                     const NormalizedFaceOptions& options) {
    if (options.crop_top < 0) throw std::invalid_argument("crop_top must not be negative");
    if (!(options.min_facing >= 0.0 && options.min_facing < 1.0))
        throw std::invalid_argument("min_facing must lie in [0, 1)");
    if (model.vertex_count() == 0 || model.face_count() == 0)
        throw std::invalid_argument("the model has no vertices or no faces");

    NormalizedFace nf;
    nf.yaw_deg_ = yaw_deg;
    nf.options_ = options;
    nf.overlay_faces_ = overlapping_faces(model);

    std::vector<bool> removed(static_cast<std::size_t>(model.face_count()), false);
    std::vector<bool> overlay(static_cast<std::size_t>(model.face_count()), false);
    for (int f : nf.overlay_faces_) {
        overlay[static_cast<std::size_t>(f)] = true;
        if (!options.fill_eye_openings) removed[static_cast<std::size_t>(f)] = true;
    }
    for (int f : hair_faces(model)) removed[static_cast<std::size_t>(f)] = true;
    // Component surfaces are removed after the placement, so the component model shares the plain one's
    // pixels.
    std::vector<bool> component(static_cast<std::size_t>(model.face_count()), false);
    if (options.component_sensitive)
        for (int f : component_faces(model)) component[static_cast<std::size_t>(f)] = true;

    const Eigen::Matrix3Xd g0 = mean_shape(model);
    const Eigen::Matrix3d r =
        yaw_deg == 0.0 ? Eigen::Matrix3d::Identity() : rotation_matrix(0.0, yaw_deg, 0.0);
    const Eigen::Matrix3Xd g = r * g0;

    // Orientation: the outward normal is the one facing the viewer (+z) in the frontal mean shape, where the
    // skin layer is a flat map (no overlaps). Keep faces that face the view enough.
    std::vector<Triangle> tris;
    std::vector<int> faces;
    for (int f = 0; f < model.face_count(); ++f) {
        if (removed[static_cast<std::size_t>(f)]) continue;
        Triangle t = model.faces[static_cast<std::size_t>(f)];
        if (!valid_face(model, t)) continue;
        // n0 = outward normal; the vertex order is chosen so the image-space (y down) signed area is
        // positive, which is the order whose model-space normal points away from the viewer.
        Eigen::Vector3d n0 = (g0.col(t[1]) - g0.col(t[0])).cross(g0.col(t[2]) - g0.col(t[0]));
        if (n0.z() > 0)
            std::swap(t[1], t[2]);
        else
            n0 = -n0;
        const double len = n0.norm();
        if (!(len > 0)) continue;
        const double facing = (r * n0).z() / len;
        if (!(facing > 0.0) || facing < options.min_facing) continue;
        tris.push_back(t);
        faces.push_back(f);
    }
    if (tris.empty()) throw std::invalid_argument("no face of the model is visible at this view");

    // Placement (Table 3.2 in our convention): leftmost and topmost kept vertices at the thesis' margins,
    // the image two pixels larger than the rounded-up extent (64 x 77 for the frontal model).
    Eigen::Matrix2Xd p(2, g.cols());
    p.row(0) = kScale * g.row(0);
    p.row(1) = -kScale * g.row(1);
    double xmin = std::numeric_limits<double>::infinity(), ymin = xmin, xmax = -xmin, ymax = -xmin;
    for (std::size_t k = 0; k < tris.size(); ++k)
        for (int v : tris[k]) {
            if (overlay[static_cast<std::size_t>(faces[k])]) continue;  // placement from the skin only
            xmin = std::min(xmin, p(0, v)), xmax = std::max(xmax, p(0, v));
            ymin = std::min(ymin, p(1, v)), ymax = std::max(ymax, p(1, v));
        }
    const double tx = kMarginX - xmin, ty = kMarginY - ymin;
    nf.width_ = static_cast<int>(std::ceil(xmax + tx)) + 2;
    const int full_height = static_cast<int>(std::ceil(ymax + ty)) + 2;
    if (options.crop_top >= full_height - 1) throw std::invalid_argument("crop_top removes the whole face");
    nf.height_ = full_height - options.crop_top;
    p.row(0).array() += tx;
    p.row(1).array() += ty - options.crop_top;
    // Snap to the Q16.16 grid the rasteriser works on, so weights computed from these doubles are exact.
    for (Eigen::Index i = 0; i < p.size(); ++i)
        p.data()[i] = static_cast<double>(internal::to_q16(p.data()[i])) / 65536.0;
    nf.vertices_ = p;
    nf.depth_ = -kScale * g.row(2).transpose();

    // Drop component surfaces and faces entirely above the crop.
    for (std::size_t k = 0; k < tris.size(); ++k) {
        const Triangle& t = tris[k];
        if (component[static_cast<std::size_t>(faces[k])]) continue;
        if (p(1, t[0]) < 0 && p(1, t[1]) < 0 && p(1, t[2]) < 0) continue;
        nf.triangles_.push_back(t);
        nf.faces_.push_back(faces[k]);
        nf.overlay_.push_back(overlay[static_cast<std::size_t>(faces[k])]);
    }

    // Owner raster: exact top-left rule, and a z-buffer on the interpolated depth where front faces still
    // overlap (nearest wins, ties keep the earlier face). Overlay faces (only with fill_eye_openings) come
    // second and take only pixels the skin left empty.
    nf.owner_ = cv::Mat(nf.height_, nf.width_, CV_16SC1, cv::Scalar(-1));
    cv::Mat zbuf(nf.height_, nf.width_, CV_64FC1, cv::Scalar(std::numeric_limits<double>::infinity()));
    cv::Mat skin_owned;
    for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) skin_owned = nf.owner_ >= 0;
        for (int k = 0; k < nf.triangle_count(); ++k) {
            if (nf.overlay_[static_cast<std::size_t>(k)] != (pass == 1)) continue;
            const Triangle& t = nf.triangles_[static_cast<std::size_t>(k)];
            internal::RasterTriangle rt{};
            for (int i = 0; i < 3; ++i) {
                rt.x[i] = internal::to_q16(p(0, t[static_cast<std::size_t>(i)]));
                rt.y[i] = internal::to_q16(p(1, t[static_cast<std::size_t>(i)]));
            }
            const double area2 = static_cast<double>(rt.area2());
            internal::rasterize(rt, nf.width_, nf.height_,
                                [&](int x, int y, std::int64_t e0, std::int64_t e1, std::int64_t e2) {
                                    const double z = (static_cast<double>(e0) * nf.depth_[t[0]] +
                                                      static_cast<double>(e1) * nf.depth_[t[1]] +
                                                      static_cast<double>(e2) * nf.depth_[t[2]]) /
                                                     area2;
                                    if (pass == 1 && skin_owned.at<std::uint8_t>(y, x)) return;
                                    double& zb = zbuf.at<double>(y, x);
                                    if (z < zb) {
                                        zb = z;
                                        nf.owner_.at<std::int16_t>(y, x) = static_cast<std::int16_t>(k);
                                    }
                                });
        }
    }
    nf.pixel_count_ = cv::countNonZero(nf.owner_ >= 0);
    return nf;
}

}  // namespace facecap::tracker
