// Renderer of the textured CANDIDE-3 mesh (the inverse warp): synthetic frames with known parameters.
#pragma once

#include <span>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/face_model.hpp"
#include "facecap/tracker/normalized_face.hpp"

namespace facecap::tracker {

// Triangles with a vertex beyond this many pixels from the origin are not drawn.
inline constexpr double kMaxRenderPx = 8192.0;

struct RenderStats {
    int pixels = 0;            // frame pixels written
    int culled_triangles = 0;  // back-facing in the image (winding opposite to the normalised face's)
};

// Draws `texture` (CV_8UC1, face.width() x face.height(), the normalised face image) into `frame` (CV_8UC1,
// background already in it) at the image vertices (2 x N pixels). Every frame pixel whose centre lies in a
// projected triangle of `face` (exact top-left fill rule, so shared edges are drawn once) gets the texture
// sampled bilinearly (clamped to the texture) at the inverse-mapped normalised coordinate, rounded. Triangles
// whose winding flips in the image are back-facing and skipped. If vertex_depth is given (N values, smaller =
// nearer, e.g. the camera z of M R g) a z-buffer resolves the remaining overlaps; otherwise later triangles
// overwrite earlier ones. Throws std::invalid_argument on wrong types or sizes (not a hot path).
RenderStats render_face(const cv::Mat& texture, const NormalizedFace& face,
                        const Eigen::Matrix2Xd& image_vertices, cv::Mat& frame,
                        std::span<const double> vertex_depth = {});

// A synthetic frame: `background` (CV_8UC1, copied) with the texture rendered at the parameters, the model
// shaped by `shaped`, with a z-buffer from the posed model's depth.
cv::Mat render_synthetic_frame(const cv::Mat& texture, const NormalizedFace& face, const ShapedModel& shaped,
                               const FaceParams& params, const cv::Mat& background);

// Camera-space depth (M R g)_z * scale of every vertex of g posed by `pose`: the z-buffer input of
// render_face.
Eigen::VectorXd posed_depth(const Eigen::Matrix3Xd& g, const Pose& pose);

}  // namespace facecap::tracker
