// Debug overlays: the projected CANDIDE-3 wireframe and points drawn onto a frame.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/candide_model.hpp"

namespace facecap::tracker {

// Draws every edge of the model's faces (or only of `faces`, indices into model.faces) once, anti-aliased
// with sub-pixel vertex positions, onto a CV_8UC1 or CV_8UC3 image. Throws std::invalid_argument on a wrong
// image type or a vertex count that does not match the model.
void draw_wireframe(cv::Mat& image, const Eigen::Matrix2Xd& vertices, const CandideModel& model,
                    const cv::Scalar& colour, int thickness = 1, const std::vector<int>& faces = {});
// Filled dots at the given vertices (all if `which` is empty).
void draw_points(cv::Mat& image, const Eigen::Matrix2Xd& vertices, const cv::Scalar& colour, int radius = 2,
                 const std::vector<int>& which = {});

}  // namespace facecap::tracker
