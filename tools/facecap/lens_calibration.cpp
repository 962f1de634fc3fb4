// Chessboard corners (findChessboardCorners + cornerSubPix) and calibrateCamera, written for the board file.
#include "lens_calibration.hpp"

#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace facecap::tools {
namespace {

std::vector<cv::Point3f> board_points(const Chessboard& b) {
    std::vector<cv::Point3f> p;
    for (int r = 0; r < b.inner.height; ++r)
        for (int c = 0; c < b.inner.width; ++c)
            p.emplace_back(static_cast<float>(c * b.square_mm), static_cast<float>(r * b.square_mm), 0.0f);
    return p;
}

bool find_corners(const cv::Mat& grey, const Chessboard& b, std::vector<cv::Point2f>& corners) {
    const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
    if (!cv::findChessboardCorners(grey, b.inner, corners, flags)) return false;
    cv::cornerSubPix(grey, corners, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
    return true;
}

std::string joined(const std::vector<std::string>& v, std::size_t most = 8) {
    std::string s;
    for (std::size_t i = 0; i < v.size() && i < most; ++i) s += (i ? ", " : "") + v[i];
    if (v.size() > most) s += ", ...";
    return s;
}

}  // namespace

LensCalibration calibrate_lens(const std::vector<std::pair<std::string, cv::Mat>>& frames,
                               const Chessboard& board, const LensCalibrationOptions& options) {
    LensCalibration out;
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> image;
    cv::Size size;
    for (const auto& [name, frame] : frames) {
        if (size.empty()) size = frame.size();
        if (frame.size() != size)
            throw std::runtime_error(name + ": " + std::to_string(frame.cols) + "x" +
                                     std::to_string(frame.rows) + ", but the first frame is " +
                                     std::to_string(size.width) + "x" + std::to_string(size.height));
        std::vector<cv::Point2f> corners;
        if (find_corners(frame, board, corners)) {
            object.push_back(board_points(board));
            image.push_back(std::move(corners));
            out.used.push_back(name);
        } else {
            out.not_found.push_back(name);
        }
    }
    if (static_cast<int>(image.size()) < options.min_views)
        throw std::runtime_error("a complete " + std::to_string(board.inner.width) + "x" +
                                 std::to_string(board.inner.height) + " chessboard was found in " +
                                 std::to_string(image.size()) + " of " + std::to_string(frames.size()) +
                                 " frames; at least " + std::to_string(options.min_views) +
                                 " are needed (not found: " + joined(out.not_found) + ")");
    cv::Mat k, dist;
    std::vector<cv::Mat> rvecs, tvecs;
    const int flags = options.free_k3 ? 0 : cv::CALIB_FIX_K3;
    out.rms_px = cv::calibrateCamera(object, image, size, k, dist, rvecs, tvecs, flags);
    board::Calibration& c = out.calibration;
    c.image_size = size;
    c.fc = {k.at<double>(0, 0), k.at<double>(1, 1)};
    c.cc = {k.at<double>(0, 2), k.at<double>(1, 2)};
    c.alpha_c = k.at<double>(0, 1) / k.at<double>(0, 0);
    for (int i = 0; i < 5 && i < static_cast<int>(dist.total()); ++i)
        c.kc[static_cast<std::size_t>(i)] = dist.at<double>(i);
    return out;
}

void write_opencv_calibration(const std::filesystem::path& file, const LensCalibration& r) {
    const board::Calibration& c = r.calibration;
    cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw std::runtime_error(file.string() + ": cannot write");
    fs << "image_width" << c.image_size.width << "image_height" << c.image_size.height;
    const cv::Matx33d k(c.fc[0], c.alpha_c * c.fc[0], c.cc[0], 0, c.fc[1], c.cc[1], 0, 0, 1);
    fs << "camera_matrix" << cv::Mat(k);
    fs << "distortion_coefficients"
       << cv::Mat(cv::Matx<double, 1, 5>(c.kc[0], c.kc[1], c.kc[2], c.kc[3], c.kc[4]));
    fs << "avg_reprojection_error" << r.rms_px;
    fs << "views_used" << static_cast<int>(r.used.size());
    fs.release();
}

std::string board_keys(const board::Calibration& c) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "calibration.enabled: true\ncalibration.convention: opencv\ncalibration.width: %d\n"
                  "calibration.height: %d\ncalibration.fc: [%.4f, %.4f]\ncalibration.cc: [%.4f, %.4f]\n"
                  "calibration.alpha_c: %.6g\ncalibration.kc: [%.6f, %.6f, %.6f, %.6f, %.6f]\n",
                  c.image_size.width, c.image_size.height, c.fc[0], c.fc[1], c.cc[0], c.cc[1], c.alpha_c,
                  c.kc[0], c.kc[1], c.kc[2], c.kc[3], c.kc[4]);
    return buf;
}

}  // namespace facecap::tools
