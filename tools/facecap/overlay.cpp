// Overlays of the host commands.
#include "overlay.hpp"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "video_io.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

cv::Mat overlay_canvas(const cv::Mat& grey) {
    cv::Mat bgr;
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
    return bgr;
}

void draw_mesh(cv::Mat& bgr, const ft::CandideModel& model, const Eigen::Matrix2Xd& v,
               const cv::Scalar& colour) {
    auto p = [&](int i) { return cv::Point2d(v(0, i), v(1, i)); };
    for (const auto& f : model.faces) {
        cv::line(bgr, p(f[0]), p(f[1]), colour, 1, cv::LINE_AA);
        cv::line(bgr, p(f[1]), p(f[2]), colour, 1, cv::LINE_AA);
        cv::line(bgr, p(f[2]), p(f[0]), colour, 1, cv::LINE_AA);
    }
}

void draw_landmarks(cv::Mat& bgr, const Eigen::Matrix2Xd& v, const ft::Landmarks& lm) {
    for (const auto* sp : ft::scored_points(lm.markup)) {
        const Eigen::Vector2d g = lm.points[static_cast<std::size_t>(ft::markup_index(*sp, lm.markup))];
        cv::drawMarker(bgr, {static_cast<int>(std::lround(g.x())), static_cast<int>(std::lround(g.y()))},
                       {0, 0, 255}, cv::MARKER_CROSS, 9, 2);
        const int k = sp->candide3[0];
        cv::circle(bgr, cv::Point2d(v(0, k), v(1, k)), 3, {0, 255, 0}, -1, cv::LINE_AA);
    }
}

void draw_caption(cv::Mat& bgr, const std::vector<std::string>& lines) {
    const double scale = std::max(0.4, bgr.rows / 960.0);
    const int thick = bgr.rows >= 720 ? 2 : 1;
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    int width = 0, base = 0;
    std::vector<int> heights;
    for (const auto& l : lines) {
        const cv::Size s = cv::getTextSize(l, font, scale, thick, &base);
        width = std::max(width, s.width);
        heights.push_back(s.height + base + 4);
    }
    int band = 4;
    for (int h : heights) band += h;
    cv::Mat roi = bgr(cv::Rect(0, 0, std::min(bgr.cols, width + 12), std::min(bgr.rows, band)));
    roi *= 0.35;  // darkened, so white text reads on any frame
    int y = 4;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        y += heights[i] - base - 2;
        cv::putText(bgr, lines[i], {6, y}, font, scale, {255, 255, 255}, thick, cv::LINE_AA);
        y += base + 2;
    }
}

OverlayWriter::OverlayWriter(const fs::path& out, const std::string& codec, int fps_num, int fps_den)
    : out_(out), codec_(codec), fps_num_(fps_num), fps_den_(fps_den), video_file_(is_video_file(out)) {
    if (video_file_) {
        if (!video_supported())
            throw std::runtime_error("--overlay " + out.string() +
                                     ": overlay videos need FFmpeg, and this facecap is built without it (a host build "
                                     "with libavformat-dev, libavcodec-dev and libswscale-dev has it); give a folder "
                                     "for JPEG overlays");
        if (out.has_parent_path()) fs::create_directories(out.parent_path());
    } else {
        if (!codec.empty())
            throw std::invalid_argument("--overlay-codec " + codec +
                                        ": only for a video --overlay (.mp4, .mkv, .mov ...)");
        fs::create_directories(out);
    }
}

OverlayWriter::~OverlayWriter() = default;

void OverlayWriter::write(const std::string& stem, const cv::Mat& bgr) {
    if (!video_file_) {
        hal::write_jpeg(out_ / (stem + ".jpg"), bgr, 90);
    } else {
        if (!video_) video_ = std::make_unique<VideoWriter>(out_, bgr.size(), fps_num_, fps_den_, codec_);
        video_->write(bgr);
    }
    ++frames_;
}

void OverlayWriter::close() {
    if (video_) video_->close();
}

std::string OverlayWriter::summary() const {
    if (!video_file_) return out_.string() + "/ (" + std::to_string(frames_) + " JPEGs)";
    return out_.string() + " (" + (video_ ? video_->codec() : codec_) + " video, " + std::to_string(frames_) +
           " frames)";
}

}  // namespace facecap::tools
