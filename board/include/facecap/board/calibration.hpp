// Camera calibration in the OpenCV/Bouguet form (fc, cc, alpha_c, kc) and distortion compensation as a
// remap table from our own Brown-Conrady code, applied with cv::remap.
#pragma once

#include <array>
#include <filesystem>

#include <opencv2/core.hpp>

#include "facecap/board/config.hpp"

namespace facecap::board {

// Intrinsics with pixel (0,0) at the centre of the top-left pixel (OpenCV's convention; Bouguet's
// Matlab cc is 1-based and is shifted by -1 on import).
struct Calibration {
    cv::Size image_size;                      // size the calibration was made at (0x0: unknown)
    std::array<double, 2> fc{1, 1};           // focal lengths in pixels
    std::array<double, 2> cc{0, 0};           // principal point in pixels
    double alpha_c = 0;                       // skew: x_pixel = fc0 * (x + alpha_c * y) + cc0
    std::array<double, 5> kc{0, 0, 0, 0, 0};  // k1, k2, p1, p2, k3

    // Normalised undistorted camera coordinates -> distorted pixel (the Brown-Conrady forward model).
    cv::Point2d distort_normalized(cv::Point2d xn) const;
    // Pixel of an ideal (undistorted) camera with the same fc, cc, alpha_c -> pixel in the real image.
    cv::Point2d distort_pixel(cv::Point2d undistorted) const;
    // The inverse: real image pixel -> ideal pixel, by fixed-point iteration of the forward model.
    cv::Point2d undistort_pixel(cv::Point2d distorted, int iterations = 50) const;
    // The same camera for frames of another size with the same aspect ratio (fc and cc scaled).
    Calibration scaled_to(cv::Size size) const;
};

// The calibration section of a board: calibration.file (an OpenCV calibration YAML) or the inline
// keys. Throws BoardError naming the key or file.
Calibration calibration_from_board(const BoardConfig& board);
// Imports an OpenCV calibration file: camera_matrix (3x3), distortion_coefficients (4, 5 or more;
// terms beyond k3 must be 0), image_width/image_height when present. Throws BoardError.
Calibration import_opencv_calibration(const std::filesystem::path& file);

// The remap table for frames of `frame_size`: output pixel (u, v) of the ideal camera samples the real
// image at distort_pixel(u, v). Built once, applied per frame.
class Undistorter {
  public:
    Undistorter(const Calibration& calibration, cv::Size frame_size);
    // dst = src undistorted (bilinear; outside the image 0). src CV_8UC1 of frame_size, views fine.
    void apply(const cv::Mat& src, cv::Mat& dst) const;
    cv::Size frame_size() const { return size_; }
    const cv::Mat& map_x() const { return map_x_; }  // CV_32FC1, for inspection
    const cv::Mat& map_y() const { return map_y_; }

  private:
    cv::Size size_;
    cv::Mat map_x_, map_y_;       // float maps
    cv::Mat fixed_xy_, fixed_a_;  // the same as cv::remap's fast fixed-point maps
};

}  // namespace facecap::board
