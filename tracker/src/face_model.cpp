// Model equation, weak-perspective and pinhole projection, parameter vector and GSA conversion.
#include "facecap/tracker/face_model.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

#include "facecap/tracker/error.hpp"
#include "facecap/tracker/internal/det_projection.hpp"

namespace facecap::tracker {

Eigen::Matrix3d rotation_matrix(double rx_deg, double ry_deg, double rz_deg) {
    const double k = std::numbers::pi / 180.0;
    const double cx = std::cos(rx_deg * k), sx = std::sin(rx_deg * k);
    const double cy = std::cos(ry_deg * k), sy = std::sin(ry_deg * k);
    const double cz = std::cos(rz_deg * k), sz = std::sin(rz_deg * k);
    Eigen::Matrix3d rx, ry, rz;
    rx << 1, 0, 0, 0, cx, -sx, 0, sx, cx;
    ry << cy, 0, sy, 0, 1, 0, -sy, 0, cy;
    rz << cz, -sz, 0, sz, cz, 0, 0, 0, 1;
    return rx * ry * rz;
}

Eigen::Matrix3d mirror_matrix() { return Eigen::Vector3d(1, -1, -1).asDiagonal(); }

AuSelection AuSelection::thesis_six(const CandideModel& model) {
    return parse(model, "AUV11,AUV2,AUV14,AUV0,AUV3,AUV5");
}

AuSelection AuSelection::parse(const CandideModel& model, std::string_view keys) {
    std::vector<int> idx;
    std::string item;
    std::istringstream ss{std::string(keys)};
    while (std::getline(ss, item, ',')) {
        while (!item.empty() && item.front() == ' ') item.erase(item.begin());
        while (!item.empty() && item.back() == ' ') item.pop_back();
        if (item.empty()) continue;
        const int i = model.animation_unit_index(item);
        if (i < 0) throw std::invalid_argument("unknown animation unit '" + item + "'");
        for (int j : idx)
            if (j == i) throw std::invalid_argument("animation unit '" + item + "' listed twice");
        idx.push_back(i);
    }
    return AuSelection(std::move(idx));
}

std::string AuSelection::to_string(const CandideModel& model) const {
    std::string out;
    for (int i : indices_) {
        if (!out.empty()) out += ',';
        out += model.animation_units.at(static_cast<std::size_t>(i)).key;
    }
    return out;
}

Eigen::VectorXd FaceParams::to_vector() const {
    Eigen::VectorXd p;
    to_vector(p);
    return p;
}

void FaceParams::to_vector(Eigen::VectorXd& p) const {
    p.resize(dims());
    p << pose.rx, pose.ry, pose.rz, pose.scale, pose.tx, pose.ty,
        Eigen::Map<const Eigen::VectorXd>(alpha.data(), static_cast<Eigen::Index>(alpha.size()));
}

FaceParams FaceParams::from_vector(const Eigen::VectorXd& p) {
    FaceParams f;
    f.assign(p);
    return f;
}

void FaceParams::assign(const Eigen::VectorXd& p) {
    if (p.size() < kPoseDims) throw std::invalid_argument("parameter vector shorter than the pose");
    pose = {p[0], p[1], p[2], p[3], p[4], p[5]};
    alpha.assign(p.data() + kPoseDims, p.data() + p.size());
}

namespace {

Eigen::Matrix3Xd dense_unit(const DeformationUnit& u, int n) {
    Eigen::Matrix3Xd d = Eigen::Matrix3Xd::Zero(3, n);
    for (const auto& disp : u.displacements) d.col(disp.vertex) = disp.delta;
    return d;
}

void check_length(const std::vector<double>& v, std::size_t n, const char* what) {
    if (!v.empty() && v.size() != n)
        throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(n) + " values, got " +
                                    std::to_string(v.size()));
}

}  // namespace

Eigen::Matrix3Xd deform_full(const CandideModel& model, const std::vector<double>& sigma,
                             const std::vector<double>& alpha) {
    check_length(sigma, model.shape_units.size(), "shape parameters");
    check_length(alpha, model.animation_units.size(), "animation parameters");
    const int n = model.vertex_count();
    Eigen::Matrix3Xd g(3, n);
    for (int i = 0; i < n; ++i) g.col(i) = model.vertices[static_cast<std::size_t>(i)];
    for (std::size_t s = 0; s < sigma.size(); ++s)
        for (const auto& d : model.shape_units[s].displacements) g.col(d.vertex) += sigma[s] * d.delta;
    for (std::size_t a = 0; a < alpha.size(); ++a)
        for (const auto& d : model.animation_units[a].displacements) g.col(d.vertex) += alpha[a] * d.delta;
    return g;
}

ShapedModel::ShapedModel(const CandideModel& model, const std::vector<double>& sigma, AuSelection selection)
    : base_(deform_full(model, sigma, {})), selection_(std::move(selection)) {
    for (int i : selection_.indices())
        au_columns_.push_back(dense_unit(model.animation_units.at(static_cast<std::size_t>(i)), model.vertex_count()));
}

ShapedModel::ShapedModel(const CandideModel& model, Eigen::Matrix3Xd base, AuSelection selection)
    : base_(std::move(base)), selection_(std::move(selection)) {
    if (base_.cols() != model.vertex_count()) throw std::invalid_argument("base shape does not match the model");
    for (int i : selection_.indices())
        au_columns_.push_back(dense_unit(model.animation_units.at(static_cast<std::size_t>(i)), model.vertex_count()));
}

Eigen::Matrix3Xd ShapedModel::deform(const std::vector<double>& alpha) const {
    if (alpha.size() != au_columns_.size())
        throw std::invalid_argument("expected " + std::to_string(au_columns_.size()) + " animation values");
    Eigen::Matrix3Xd g = base_;
    for (std::size_t k = 0; k < alpha.size(); ++k) g += alpha[k] * au_columns_[k];
    return g;
}

void ShapedModel::set_camera(const PinholeCamera& cam) {
    if (!(cam.fx > 0 && cam.fy > 0 && std::isfinite(cam.fx) && std::isfinite(cam.fy) && std::isfinite(cam.cx) &&
          std::isfinite(cam.cy)))
        throw std::invalid_argument("pinhole camera: fx and fy must be positive and every intrinsic finite");
    camera_ = cam;
    has_camera_ = true;
}

Eigen::Matrix2Xd ShapedModel::project(const FaceParams& p) const {
    return has_camera_ ? project_pinhole_params(deform(p.alpha), p.pose, camera_) : project_weak(deform(p.alpha), p.pose);
}

Eigen::Matrix2Xd project_weak(const Eigen::Matrix3Xd& g, const Pose& pose) {
    const Eigen::Matrix3d mr = mirror_matrix() * rotation_matrix(pose.rx, pose.ry, pose.rz);
    Eigen::Matrix2Xd out = pose.scale * (mr.topRows<2>() * g);
    out.row(0).array() += pose.tx;
    out.row(1).array() += pose.ty;
    return out;
}

Eigen::Matrix2Xd project_pinhole(const Eigen::Matrix3Xd& g, const HeadPose3d& head, const PinholeCamera& cam) {
    const Eigen::Matrix3d mr = mirror_matrix() * rotation_matrix(head.rx, head.ry, head.rz);
    Eigen::Matrix3Xd xc = head.mm_per_unit * (mr * g);
    xc.colwise() += head.t_mm;
    Eigen::Matrix2Xd out(2, g.cols());
    for (Eigen::Index i = 0; i < g.cols(); ++i) {
        const double z = xc(2, i);
        if (!(z > 1e-6)) throw std::domain_error("vertex " + std::to_string(i) + " is behind the camera");
        out(0, i) = cam.fx * xc(0, i) / z + cam.cx;
        out(1, i) = cam.fy * xc(1, i) / z + cam.cy;
    }
    return out;
}

Eigen::Matrix2Xd project_pinhole_params(const Eigen::Matrix3Xd& g, const Pose& pose, const PinholeCamera& cam) {
    const Eigen::Matrix3d mr = mirror_matrix() * rotation_matrix(pose.rx, pose.ry, pose.rz);
    const Eigen::Matrix3Xd q = mr * g;
    Eigen::Matrix2Xd out(2, g.cols());
    const double s = pose.scale, sy = pose.scale * (cam.fy / cam.fx);
    for (Eigen::Index i = 0; i < g.cols(); ++i) {
        const double w = 1.0 + s * q(2, i) / cam.fx;
        if (!(w > kMinPinholeDepth)) {
            out(0, i) = out(1, i) = kBehindCameraPx;
            continue;
        }
        out(0, i) = cam.cx + ((pose.tx - cam.cx) + s * q(0, i)) / w;
        out(1, i) = cam.cy + ((pose.ty - cam.cy) + sy * q(1, i)) / w;
    }
    return out;
}

void project_deterministic_pinhole(const ShapedModel& shaped, const Eigen::VectorXd& p, const PinholeCamera& cam,
                                   Eigen::Matrix2Xd& out) {
    const internal::DetRotation r = internal::det_mirrored_rotation(p);
    const double s = p[3], tx = p[4] - cam.cx, ty = p[5] - cam.cy;
    const double s_y = s * (cam.fy / cam.fx), s_z = s / cam.fx;
    const int n = static_cast<int>(shaped.base().cols());
    for (int i = 0; i < n; ++i) {
        double x, y, z;
        internal::det_deformed_vertex(shaped, p, i, x, y, z);
        const double w = 1.0 + s_z * (r.r20 * x + r.r21 * y + r.r22 * z);
        if (!(w > kMinPinholeDepth)) {
            out(0, i) = out(1, i) = kBehindCameraPx;
            continue;
        }
        out(0, i) = cam.cx + (tx + s * (r.r00 * x + r.r01 * y + r.r02 * z)) / w;
        out(1, i) = cam.cy + (ty + s_y * (r.r10 * x + r.r11 * y + r.r12 * z)) / w;
    }
}

HeadPose3d pinhole_head_pose(const Pose& pose, const PinholeCamera& cam, double mm_per_unit) {
    HeadPose3d h;
    h.rx = pose.rx, h.ry = pose.ry, h.rz = pose.rz;
    h.mm_per_unit = mm_per_unit;
    const double z = cam.fx * mm_per_unit / pose.scale;
    h.t_mm = Eigen::Vector3d((pose.tx - cam.cx) * z / cam.fx, (pose.ty - cam.cy) * z / cam.fy, z);
    return h;
}

Pose pinhole_params(const HeadPose3d& head, const PinholeCamera& cam) {
    const double z = head.t_mm.z();
    return {head.rx,
            head.ry,
            head.rz,
            cam.fx * head.mm_per_unit / z,
            cam.cx + cam.fx * head.t_mm.x() / z,
            cam.cy + cam.fy * head.t_mm.y() / z};
}

Gsa to_gsa(const CandideModel& model, const Pose& pose, const std::vector<double>& sigma,
           const std::vector<double>& alpha_full) {
    check_length(sigma, model.shape_units.size(), "shape parameters");
    check_length(alpha_full, model.animation_units.size(), "animation parameters");
    Gsa g;
    g.tx = static_cast<float>(pose.tx);
    g.ty = static_cast<float>(pose.ty);
    g.tz = 0;
    g.rx = static_cast<float>(pose.rx);
    g.ry = static_cast<float>(pose.ry);
    g.rz = static_cast<float>(pose.rz);
    g.zx = g.zy = g.zz = static_cast<float>(pose.scale);
    g.shape.assign(model.shape_units.size(), 0.0f);
    g.animation.assign(model.animation_units.size(), 0.0f);
    for (std::size_t i = 0; i < sigma.size(); ++i) g.shape[i] = static_cast<float>(sigma[i]);
    for (std::size_t i = 0; i < alpha_full.size(); ++i) g.animation[i] = static_cast<float>(alpha_full[i]);
    return g;
}

void from_gsa(const CandideModel& model, const Gsa& gsa, const std::string& source, Pose& pose,
              std::vector<double>& sigma, std::vector<double>& alpha_full) {
    if (gsa.shape.size() != model.shape_units.size())
        throw InputError(source, 0, "has " + std::to_string(gsa.shape.size()) + " shape values, the model has " +
                                        std::to_string(model.shape_units.size()) + " shape units");
    if (gsa.animation.size() != model.animation_units.size())
        throw InputError(source, 0, "has " + std::to_string(gsa.animation.size()) +
                                        " animation values, the model has " +
                                        std::to_string(model.animation_units.size()) + " animation units");
    pose = {gsa.rx, gsa.ry, gsa.rz, gsa.zx, gsa.tx, gsa.ty};
    sigma.assign(gsa.shape.begin(), gsa.shape.end());
    alpha_full.assign(gsa.animation.begin(), gsa.animation.end());
}

std::vector<double> expand_alpha(const CandideModel& model, const AuSelection& sel, const std::vector<double>& alpha) {
    if (alpha.size() != static_cast<std::size_t>(sel.size()))
        throw std::invalid_argument("alpha does not match the AU selection");
    std::vector<double> full(model.animation_units.size(), 0.0);
    for (int k = 0; k < sel.size(); ++k) full[static_cast<std::size_t>(sel.indices()[static_cast<std::size_t>(k)])] = alpha[static_cast<std::size_t>(k)];
    return full;
}

std::vector<double> select_alpha(const AuSelection& sel, const std::vector<double>& alpha_full) {
    std::vector<double> a;
    for (int i : sel.indices()) a.push_back(alpha_full.at(static_cast<std::size_t>(i)));
    return a;
}

FaceParams face_params_from_gsa(const CandideModel& model, const AuSelection& sel, const Gsa& gsa,
                                const std::string& source) {
    Pose pose;
    std::vector<double> sigma, alpha_full;
    from_gsa(model, gsa, source, pose, sigma, alpha_full);
    return {pose, select_alpha(sel, alpha_full)};
}

}  // namespace facecap::tracker
