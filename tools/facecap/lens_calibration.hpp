// Lens calibration from chessboard frames (host only: OpenCV's calib3d, the one exception to core and
// imgproc; the unit never links it). `facecap calibrate` writes what the board file's calibration.file reads.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/board/calibration.hpp"

namespace facecap::tools {

struct Chessboard {
    cv::Size inner{9, 6};   // inner corners per row and column
    double square_mm = 25;  // side of one square
};

struct LensCalibrationOptions {
    bool free_k3 = false;  // estimate k3 too (needs views that fill the image's corners)
    int min_views = 5;
};

struct LensCalibration {
    board::Calibration calibration;      // fc, cc, kc (k1 k2 p1 p2 k3), image_size; alpha_c = 0
    double rms_px = 0;                   // RMS reprojection error over every corner of the views used
    std::vector<std::string> used;       // frames whose chessboard was found
    std::vector<std::string> not_found;  // frames without a complete chessboard
};

// Finds the chessboard in each grey frame (sub-pixel corners) and calibrates the camera. Throws
// std::runtime_error naming the frames when fewer than options.min_views have a complete board, or frames of
// different sizes.
LensCalibration calibrate_lens(const std::vector<std::pair<std::string, cv::Mat>>& frames,
                               const Chessboard& board, const LensCalibrationOptions& options = {});

// The OpenCV calibration YAML that board::import_opencv_calibration reads (camera_matrix,
// distortion_coefficients, image_width, image_height) plus avg_reprojection_error and the views used.
void write_opencv_calibration(const std::filesystem::path& file, const LensCalibration& result);

// The same calibration as inline board keys (calibration.width ... calibration.kc), one per line.
std::string board_keys(const board::Calibration& c);

}  // namespace facecap::tools
