// Debug overlays: wireframe edges (each once) and vertex dots, sub-pixel and anti-aliased.
#include "facecap/tracker/overlay.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

#include <opencv2/imgproc.hpp>

namespace facecap::tracker {

namespace {

constexpr int kShift = 4;  // cv::line fractional bits
constexpr double kLimit = 1 << 20;

void check_image(const cv::Mat& image) {
    if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_8UC3))
        throw std::invalid_argument("overlay: image must be CV_8UC1 or CV_8UC3");
}

bool to_point(const Eigen::Matrix2Xd& v, int i, cv::Point& p) {
    const double x = v(0, i), y = v(1, i);
    if (!(std::abs(x) < kLimit && std::abs(y) < kLimit)) return false;  // also rejects NaN
    p = cv::Point(static_cast<int>(std::lround(x * (1 << kShift))),
                  static_cast<int>(std::lround(y * (1 << kShift))));
    return true;
}

}  // namespace

void draw_wireframe(cv::Mat& image, const Eigen::Matrix2Xd& vertices, const CandideModel& model,
                    const cv::Scalar& colour, int thickness, const std::vector<int>& faces) {
    check_image(image);
    if (vertices.cols() != model.vertex_count())
        throw std::invalid_argument("draw_wireframe: expected " + std::to_string(model.vertex_count()) +
                                    " vertices, got " + std::to_string(vertices.cols()));
    std::set<std::pair<int, int>> edges;
    auto add_face = [&](int f) {
        if (f < 0 || f >= model.face_count())
            throw std::invalid_argument("draw_wireframe: no face " + std::to_string(f));
        const Triangle& t = model.faces[static_cast<std::size_t>(f)];
        for (int k = 0; k < 3; ++k) {
            const int a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
            edges.emplace(std::min(a, b), std::max(a, b));
        }
    };
    if (faces.empty())
        for (int f = 0; f < model.face_count(); ++f) add_face(f);
    else
        for (int f : faces) add_face(f);
    for (const auto& [a, b] : edges) {
        cv::Point pa, pb;
        if (to_point(vertices, a, pa) && to_point(vertices, b, pb))
            cv::line(image, pa, pb, colour, thickness, cv::LINE_AA, kShift);
    }
}

void draw_points(cv::Mat& image, const Eigen::Matrix2Xd& vertices, const cv::Scalar& colour, int radius,
                 const std::vector<int>& which) {
    check_image(image);
    auto draw = [&](int i) {
        if (i < 0 || i >= vertices.cols())
            throw std::invalid_argument("draw_points: no vertex " + std::to_string(i));
        cv::Point p;
        if (to_point(vertices, i, p))
            cv::circle(image, p, radius << kShift, colour, cv::FILLED, cv::LINE_AA, kShift);
    };
    if (which.empty())
        for (int i = 0; i < vertices.cols(); ++i) draw(i);
    else
        for (int i : which) draw(i);
}

}  // namespace facecap::tracker
