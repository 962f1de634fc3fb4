// Normalised face models (thesis 3.4.3, 4.2.2, 4.3, 5.1): the fixed 2D destination mesh every frame is warped
// to.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/candide_model.hpp"

namespace facecap::tracker {

struct NormalizedFaceOptions {
    // Rows removed from the top of the 77-row image (thesis 4.2.2). The crop removes rows: pixel (0,0) is the
    // top-left pixel of the cropped image and vertex coordinates are given in that image (y shifted by
    // -crop_top).
    int crop_top = 7;
    // Also remove the surfaces between components of thesis Table 5.1.
    bool component_sensitive = false;
    // A face is kept at a view only if cos(angle between its outward normal and the viewing direction) is at
    // least this (0.2 = 78.5 degrees); back-facing faces (cos <= 0) are always dropped.
    double min_facing = 0.2;
    // The eyeball and iris surfaces overlap the eyelids, so they are left out (see overlay_faces()), which
    // leaves the eye openings out of the mask. With this set they fill exactly the pixels no other face
    // covers.
    bool fill_eye_openings = false;
};

// A normalised face: the mean shape rotated by the view's yaw, projected at 50 px per model unit into a small
// image in our image convention (M = diag(1,-1,-1): the subject's left on the image's right, y down, pixel
// (0,0) = centre of the top-left pixel). Thesis Table 3.2 rotates by 180 degrees about z in Matlab
// coordinates, which mirrors left-right; we keep the camera's convention instead, so our frontal image is the
// thesis' image mirrored about the face's centre line (which lands on the same column, 31.11, 0-based).
class NormalizedFace {
  public:
    static constexpr double kScale = 50.0;  // pixels per model unit (Table 3.2)
    static constexpr double kMarginX =
        0.61;  // leftmost kept vertex lands here (0-based; Table 3.2: 1.61 1-based)
    static constexpr double kMarginY = 0.626;  // topmost kept vertex, before the crop

    // Frontal model: 64 x 77 before the crop (64 x 70 with the default crop), Table 3.2 surfaces removed.
    static NormalizedFace frontal(const CandideModel& model, const NormalizedFaceOptions& options = {});
    // View model for yaw (degrees, +yaw = the subject turns to their own left): back-facing and foreshortened
    // faces are dropped, faces still overlapping in 2D are resolved per pixel by depth (nearest wins).
    static NormalizedFace view(const CandideModel& model, double yaw_deg,
                               const NormalizedFaceOptions& options = {});

    int width() const { return width_; }
    int height() const { return height_; }
    double yaw_deg() const { return yaw_deg_; }
    const NormalizedFaceOptions& options() const { return options_; }
    int vertex_count() const { return static_cast<int>(vertices_.cols()); }

    // Destination vertices (2 x N, every model vertex), in pixels of this image, snapped to multiples of
    // 2^-16 px so the rasterisation is exact. Vertices above a crop have negative y.
    const Eigen::Matrix2Xd& vertices() const { return vertices_; }
    // Per-vertex depth along the viewing direction in pixels, smaller = nearer (camera z of M R g, times 50).
    const Eigen::VectorXd& depth() const { return depth_; }
    // Faces used, as indices into CandideModel::faces, ascending. Local triangle t is faces()[t].
    const std::vector<int>& faces() const { return faces_; }
    // Vertex indices of local triangle t, ordered so its signed area in this image is positive
    // ((b-a) x (c-a) > 0 with y down, i.e. clockwise on screen).
    const std::vector<Triangle>& triangles() const { return triangles_; }
    int triangle_count() const { return static_cast<int>(triangles_.size()); }
    // Which local triangle owns each pixel (CV_16SC1, -1 outside): exactly one per mask pixel.
    const cv::Mat& owner() const { return owner_; }
    // CV_8UC1, 255 inside the face.
    cv::Mat mask() const;
    int pixel_count() const { return pixel_count_; }

    // Faces whose interior overlaps an earlier face of the file in the frontal 2D projection (the eyeball and
    // iris surfaces of CANDIDE-3.1.4); model-intrinsic, the same for every view. They are left out, or with
    // fill_eye_openings used only on pixels no other face covers.
    const std::vector<int>& overlay_faces() const { return overlay_faces_; }
    // Whether local triangle t is one of the overlay faces (only with fill_eye_openings).
    bool is_overlay(int t) const { return overlay_[static_cast<std::size_t>(t)]; }

  private:
    static NormalizedFace build(const CandideModel& model, double yaw_deg,
                                const NormalizedFaceOptions& options);

    int width_ = 0, height_ = 0;
    double yaw_deg_ = 0;
    NormalizedFaceOptions options_;
    Eigen::Matrix2Xd vertices_;
    Eigen::VectorXd depth_;
    std::vector<int> faces_;
    std::vector<Triangle> triangles_;
    cv::Mat owner_;
    int pixel_count_ = 0;
    std::vector<int> overlay_faces_;
    std::vector<bool> overlay_;
};

// Surfaces of thesis Table 3.2 (hair) and Table 5.1 (between components), as indices into model.faces.
// Throws std::invalid_argument naming a listed vertex triple the model has no face for.
std::vector<int> hair_faces(const CandideModel& model);
std::vector<int> component_faces(const CandideModel& model);
// Faces whose 2D interior overlaps an earlier face (file order, greedy) in the frontal projection of the mean
// shape.
std::vector<int> overlapping_faces(const CandideModel& model);

}  // namespace facecap::tracker
