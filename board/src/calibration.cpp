// Brown-Conrady distortion, its inverse, calibration import and the undistortion remap table.
#include "facecap/board/calibration.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace facecap::board {

cv::Point2d Calibration::distort_normalized(cv::Point2d p) const {
    const double x = p.x, y = p.y;
    const double r2 = x * x + y * y;
    const double radial = 1 + kc[0] * r2 + kc[1] * r2 * r2 + kc[4] * r2 * r2 * r2;
    const double xd = x * radial + 2 * kc[2] * x * y + kc[3] * (r2 + 2 * x * x);
    const double yd = y * radial + kc[2] * (r2 + 2 * y * y) + 2 * kc[3] * x * y;
    return {fc[0] * (xd + alpha_c * yd) + cc[0], fc[1] * yd + cc[1]};
}

namespace {
cv::Point2d to_normalized(const Calibration& c, cv::Point2d pixel) {
    const double y = (pixel.y - c.cc[1]) / c.fc[1];
    const double x = (pixel.x - c.cc[0]) / c.fc[0] - c.alpha_c * y;
    return {x, y};
}
}  // namespace

cv::Point2d Calibration::distort_pixel(cv::Point2d undistorted) const {
    return distort_normalized(to_normalized(*this, undistorted));
}

cv::Point2d Calibration::undistort_pixel(cv::Point2d distorted, int iterations) const {
    const cv::Point2d d = to_normalized(*this, distorted);
    cv::Point2d p = d;
    for (int i = 0; i < iterations; ++i) {
        const double r2 = p.x * p.x + p.y * p.y;
        const double radial = 1 + kc[0] * r2 + kc[1] * r2 * r2 + kc[4] * r2 * r2 * r2;
        const double dx = 2 * kc[2] * p.x * p.y + kc[3] * (r2 + 2 * p.x * p.x);
        const double dy = kc[2] * (r2 + 2 * p.y * p.y) + 2 * kc[3] * p.x * p.y;
        p = {(d.x - dx) / radial, (d.y - dy) / radial};
    }
    return {fc[0] * (p.x + alpha_c * p.y) + cc[0], fc[1] * p.y + cc[1]};
}

Calibration Calibration::scaled_to(cv::Size size) const {
    if (image_size.width <= 0 || image_size == size) return *this;
    const double sx = static_cast<double>(size.width) / image_size.width;
    const double sy = static_cast<double>(size.height) / image_size.height;
    Calibration c = *this;
    c.image_size = size;
    c.fc = {fc[0] * sx, fc[1] * sy};
    // Pixel centres: continuous coordinate = pixel + 0.5 scales, then back.
    c.cc = {(cc[0] + 0.5) * sx - 0.5, (cc[1] + 0.5) * sy - 0.5};
    return c;
}

Calibration import_opencv_calibration(const std::filesystem::path& file) {
    const std::string where = file.string();
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) throw BoardError(where, "", "calibration file not found");
    cv::Mat k, d;
    Calibration c;
    try {
        cv::FileStorage fs(file.string(), cv::FileStorage::READ);
        if (!fs.isOpened()) throw BoardError(where, "", "cannot open or parse");
        fs["camera_matrix"] >> k;
        fs["distortion_coefficients"] >> d;
        int w = 0, h = 0;
        if (!fs["image_width"].empty()) fs["image_width"] >> w;
        if (!fs["image_height"].empty()) fs["image_height"] >> h;
        c.image_size = {w, h};
    } catch (const cv::Exception& e) {
        throw BoardError(where, "", "parse error: " + e.msg);
    }
    if (k.empty() || k.rows != 3 || k.cols != 3)
        throw BoardError(where, "camera_matrix", "missing or not 3x3");
    if (d.empty() || d.total() < 4)
        throw BoardError(where, "distortion_coefficients", "missing or fewer than 4 terms");
    k.convertTo(k, CV_64F);
    d.convertTo(d, CV_64F);
    const double* kd = k.ptr<double>();
    const double* dd = d.ptr<double>();
    if (!(kd[0] > 0) || !(kd[4] > 0))
        throw BoardError(where, "camera_matrix", "focal lengths must be positive");
    c.fc = {kd[0], kd[4]};
    c.cc = {kd[2], kd[5]};
    c.alpha_c = kd[1] / kd[0];  // OpenCV stores the skew as fx * alpha_c
    for (std::size_t i = 0; i < 5 && i < d.total(); ++i) c.kc[i] = dd[i];
    for (std::size_t i = 5; i < d.total(); ++i)
        if (dd[i] != 0)
            throw BoardError(
                where, "distortion_coefficients",
                "rational or thin-prism terms (k4..) are not supported; recalibrate with k1, k2, p1, p2, k3");
    return c;
}

Calibration calibration_from_board(const BoardConfig& board) {
    const std::string f = board.file().string();
    Calibration c;
    if (board.has("calibration.file")) {
        c = import_opencv_calibration(board.text("calibration.file"));
    } else {
        for (const char* key : {"calibration.fc", "calibration.cc", "calibration.kc"})
            if (!board.has(key)) throw BoardError(f, key, "missing (needed for the calibration)");
        const auto& fc = board.numbers("calibration.fc");
        const auto& cc = board.numbers("calibration.cc");
        const auto& kc = board.numbers("calibration.kc");
        if (!(fc[0] > 0) || !(fc[1] > 0))
            throw BoardError(f, "calibration.fc", "focal lengths must be positive");
        c.fc = {fc[0], fc[1]};
        c.cc = {cc[0], cc[1]};
        c.alpha_c = board.number("calibration.alpha_c");
        for (std::size_t i = 0; i < kc.size(); ++i) c.kc[i] = kc[i];
        if (board.text("calibration.convention") == "bouguet") c.cc = {cc[0] - 1, cc[1] - 1};
    }
    if (board.has("calibration.width") != board.has("calibration.height"))
        throw BoardError(f, "calibration.width",
                         "give both calibration.width and calibration.height, or neither");
    if (board.has("calibration.width"))
        c.image_size = {static_cast<int>(board.integer("calibration.width")),
                        static_cast<int>(board.integer("calibration.height"))};
    if (c.image_size.width <= 0)
        c.image_size = {static_cast<int>(board.integer("camera.width")),
                        static_cast<int>(board.integer("camera.height"))};
    return c;
}

Undistorter::Undistorter(const Calibration& calibration, cv::Size frame_size) : size_(frame_size) {
    if (frame_size.width <= 0 || frame_size.height <= 0)
        throw std::invalid_argument("Undistorter: empty frame size");
    const Calibration& in = calibration;
    if (in.image_size.width > 0) {
        const double a = static_cast<double>(in.image_size.width) * frame_size.height;
        const double b = static_cast<double>(in.image_size.height) * frame_size.width;
        if (std::abs(a - b) > 0.01 * a)
            throw std::invalid_argument("Undistorter: calibration made at " +
                                        std::to_string(in.image_size.width) + "x" +
                                        std::to_string(in.image_size.height) + " does not fit frames of " +
                                        std::to_string(frame_size.width) + "x" +
                                        std::to_string(frame_size.height) + " (another aspect ratio)");
    }
    const Calibration c = in.scaled_to(frame_size);
    map_x_.create(frame_size, CV_32FC1);
    map_y_.create(frame_size, CV_32FC1);
    for (int v = 0; v < frame_size.height; ++v) {
        float* mx = map_x_.ptr<float>(v);
        float* my = map_y_.ptr<float>(v);
        for (int u = 0; u < frame_size.width; ++u) {
            const cv::Point2d p = c.distort_pixel({static_cast<double>(u), static_cast<double>(v)});
            mx[u] = static_cast<float>(p.x);
            my[u] = static_cast<float>(p.y);
        }
    }
    cv::convertMaps(map_x_, map_y_, fixed_xy_, fixed_a_, CV_16SC2);
}

void Undistorter::apply(const cv::Mat& src, cv::Mat& dst) const {
    if (src.type() != CV_8UC1 || src.size() != size_)
        throw std::invalid_argument("Undistorter: need CV_8UC1 frames of " + std::to_string(size_.width) +
                                    "x" + std::to_string(size_.height));
    cv::remap(src, dst, fixed_xy_, fixed_a_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
}

}  // namespace facecap::board
