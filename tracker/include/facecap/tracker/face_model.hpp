// The CANDIDE-3 model equation (thesis 4.2.1): g = M Z Rx Ry Rz (g-bar + S sigma + A alpha) + T, projected.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/gsa.hpp"

namespace facecap::tracker {

// Global motion. Conventions (docs/model.md): degrees; +rx = chin down (pitch), +ry = the subject turns
// to their own left, +rz = the face turns counter-clockwise as seen in the image; scale = pixels per model unit;
// tx, ty = image position of the model origin in pixels, image y down, (0,0) = centre of the top-left pixel.
struct Pose {
    double rx = 0, ry = 0, rz = 0;
    double scale = 1;
    double tx = 0, ty = 0;
};

// R = Rx(rx) Ry(ry) Rz(rz), angles in degrees, exactly as the thesis' matrices.
Eigen::Matrix3d rotation_matrix(double rx_deg, double ry_deg, double rz_deg);

// M: model space (+y up, +z towards the viewer) to image space (+y down). diag(1, -1, -1) is a proper
// rotation, so an upright face is not mirrored: the subject's left (+x) lands on the image's right.
Eigen::Matrix3d mirror_matrix();

// The animation units tracked, as indices into CandideModel::animation_units (file order).
class AuSelection {
public:
    AuSelection() = default;
    explicit AuSelection(std::vector<int> indices) : indices_(std::move(indices)) {}
    // The six units of thesis 3.8 in its order: AUV11 jaw drop, AUV2 lip stretcher, AUV14 lip corner
    // depressor, AUV0 upper lip raiser, AUV3 brow lowerer, AUV5 outer brow raiser.
    static AuSelection thesis_six(const CandideModel& model);
    // Comma-separated unit keys ("AUV11,AUV2,AUV6"); throws std::invalid_argument naming an unknown key.
    static AuSelection parse(const CandideModel& model, std::string_view keys);

    const std::vector<int>& indices() const { return indices_; }
    int size() const { return static_cast<int>(indices_.size()); }
    std::string to_string(const CandideModel& model) const;

private:
    std::vector<int> indices_;
};

// The tracked parameter vector p' = [rx, ry, rz, scale, tx, ty, alpha...] (thesis 3.2).
struct FaceParams {
    Pose pose;
    std::vector<double> alpha;  // one per selected unit

    static constexpr int kPoseDims = 6;
    int dims() const { return kPoseDims + static_cast<int>(alpha.size()); }
    Eigen::VectorXd to_vector() const;
    static FaceParams from_vector(const Eigen::VectorXd& p);
    // In place: reuse `out`'s / this object's storage when the sizes already match (no allocation per frame).
    void to_vector(Eigen::VectorXd& out) const;
    void assign(const Eigen::VectorXd& p);
};

// A pinhole camera (OpenCV/Bouguet intrinsics, pixels) for a head-mounted camera 10-20 cm from the face.
struct PinholeCamera {
    double fx = 1000, fy = 1000;
    double cx = 0, cy = 0;
};

// A person's model: g-bar + S sigma folded into one base shape, with the selected AU columns dense.
class ShapedModel {
public:
    ShapedModel(const CandideModel& model, const std::vector<double>& sigma, AuSelection selection);
    // From an explicit person base shape (3 x N), e.g. shape units plus person-specific terms.
    ShapedModel(const CandideModel& model, Eigen::Matrix3Xd base, AuSelection selection);

    int vertex_count() const { return static_cast<int>(base_.cols()); }
    const AuSelection& selection() const { return selection_; }
    const Eigen::Matrix3Xd& base() const { return base_; }
    // Dense displacement field (3 x N) of selected unit k.
    const Eigen::Matrix3Xd& au_column(int k) const { return au_columns_[static_cast<std::size_t>(k)]; }

    // g-bar + S sigma + A alpha in model units (3 x N).
    Eigen::Matrix3Xd deform(const std::vector<double>& alpha) const;
    // Image coordinates (2 x N) of the deformed, posed model: weak perspective, or with a camera set the
    // pinhole projection in the same parameters (project_pinhole_params).
    Eigen::Matrix2Xd project(const FaceParams& p) const;

    // The projection used by project() and by project_deterministic(): none = weak perspective.
    // Throws std::invalid_argument unless fx, fy > 0 and every intrinsic is finite.
    void set_camera(const PinholeCamera& cam);
    const PinholeCamera* camera() const { return has_camera_ ? &camera_ : nullptr; }

private:
    Eigen::Matrix3Xd base_;
    std::vector<Eigen::Matrix3Xd> au_columns_;  // dense displacement field per selected unit
    AuSelection selection_;
    PinholeCamera camera_;
    bool has_camera_ = false;
};

// g-bar + S sigma + A alpha with every unit of the file (sigma and alpha full length, or empty = zeros).
Eigen::Matrix3Xd deform_full(const CandideModel& model, const std::vector<double>& sigma,
                             const std::vector<double>& alpha);

// Weak perspective: x = s (M R v)_x + tx, y = s (M R v)_y + ty.
Eigen::Matrix2Xd project_weak(const Eigen::Matrix3Xd& g, const Pose& pose);

// Head in the camera frame (x right, y down, z forward): X_cam = t_mm + mm_per_unit * M R v.
struct HeadPose3d {
    double rx = 0, ry = 0, rz = 0;  // degrees, as Pose
    Eigen::Vector3d t_mm = Eigen::Vector3d(0, 0, 150);
    double mm_per_unit = 90;  // CANDIDE-3 spans ~2.2 units from chin to crown
};
// Throws std::domain_error if a vertex lies at or behind the camera plane.
Eigen::Matrix2Xd project_pinhole(const Eigen::Matrix3Xd& g, const HeadPose3d& head, const PinholeCamera& cam);

// The pinhole projection in the tracker's parameters (docs/model.md, "Pinhole tracking"): scale = fx *
// mm_per_unit / Z and (tx, ty) = the image of the head origin, so with q = M R v (model units)
//   x = cx + ((tx - cx) + s q_x) / w,  y = cy + ((ty - cy) + s (fy / fx) q_y) / w,  w = 1 + s q_z / fx.
// It equals project_pinhole of the head pose given by pinhole_head_pose (any mm_per_unit: only mm_per_unit /
// Z matters) and tends to project_weak as fx and the distance grow together. A vertex at or behind the camera
// plane (w <= kMinPinholeDepth) is placed at kBehindCameraPx, far outside any frame.
inline constexpr double kMinPinholeDepth = 0.05;
inline constexpr double kBehindCameraPx = 1e7;
Eigen::Matrix2Xd project_pinhole_params(const Eigen::Matrix3Xd& g, const Pose& pose, const PinholeCamera& cam);
// The same with the deterministic arithmetic of the fixed-point path (sin/cos from basic IEEE operations,
// scalar loops, no libm): the same bits on every CPU. Writes into out (2 x N, sized by the caller).
void project_deterministic_pinhole(const ShapedModel& shaped, const Eigen::VectorXd& p, const PinholeCamera& cam,
                                   Eigen::Matrix2Xd& out);
// Tracker parameters <-> the head in camera space (mm): Z = fx * mm_per_unit / scale, X = (tx - cx) Z / fx,
// Y = (ty - cy) Z / fy; rotations unchanged.
HeadPose3d pinhole_head_pose(const Pose& pose, const PinholeCamera& cam, double mm_per_unit);
Pose pinhole_params(const HeadPose3d& head, const PinholeCamera& cam);

// GSA conversion: GSA holds every shape and animation unit; the selection picks the tracked ones.
Gsa to_gsa(const CandideModel& model, const Pose& pose, const std::vector<double>& sigma,
           const std::vector<double>& alpha_full);
// Throws InputError if the GSA's unit counts do not match the model.
void from_gsa(const CandideModel& model, const Gsa& gsa, const std::string& source, Pose& pose,
              std::vector<double>& sigma, std::vector<double>& alpha_full);
// Expands tracked alpha to a full-length vector (zeros elsewhere) and back.
std::vector<double> expand_alpha(const CandideModel& model, const AuSelection& sel, const std::vector<double>& alpha);
std::vector<double> select_alpha(const AuSelection& sel, const std::vector<double>& alpha_full);
// The tracked parameters a GSA holds: its pose and its animation values of the units `sel` tracks (the
// shape is the person's and not tracked). The one way every tool and the unit read parameters from a GSA.
// Throws InputError naming `source` if the GSA's unit counts do not match the model.
FaceParams face_params_from_gsa(const CandideModel& model, const AuSelection& sel, const Gsa& gsa,
                                const std::string& source);

}  // namespace facecap::tracker
