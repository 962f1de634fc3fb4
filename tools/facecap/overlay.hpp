// Overlays of the host commands (adapt, track): the fitted CANDIDE-3 mesh drawn on the frame, with the
// landmarks (adapt) or the tracker's state and view (track), written as JPEGs or as one video.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/landmarks.hpp"

namespace facecap::tools {

class VideoWriter;

// The grey frame as BGR, to draw on.
cv::Mat overlay_canvas(const cv::Mat& grey);
// The mesh's triangles, anti-aliased lines of `bgr_colour`, at the projected vertices `v` (2 x vertex count).
void draw_mesh(cv::Mat& bgr, const tracker::CandideModel& model, const Eigen::Matrix2Xd& v,
               const cv::Scalar& bgr_colour);
// The scored landmarks of points.yaml (red crosses) and the model vertex each is measured at (green dots).
void draw_landmarks(cv::Mat& bgr, const Eigen::Matrix2Xd& v, const tracker::Landmarks& lm);
// Lines of text at the top left, white on a dark band, scaled with the frame height (readable at 576 rows).
void draw_caption(cv::Mat& bgr, const std::vector<std::string>& lines);

// Where overlays go: a video file when `out` has a video extension (.mp4 .mkv .mov ...; needs FFmpeg, checked
// when constructed), else a folder of OUT/<stem>.jpg (libjpeg-turbo, quality 90), created if needed.
class OverlayWriter {
  public:
    // `codec`: the video's FFmpeg encoder (empty: H.264, see VideoWriter); `fps_num/fps_den`: the video's
    // rate.
    OverlayWriter(const std::filesystem::path& out, const std::string& codec = {}, int fps_num = 25,
                  int fps_den = 1);
    ~OverlayWriter();
    OverlayWriter(const OverlayWriter&) = delete;
    OverlayWriter& operator=(const OverlayWriter&) = delete;

    // One frame (CV_8UC3); a video takes the size of its first frame, and every frame after it must match it.
    void write(const std::string& stem, const cv::Mat& bgr);
    // Finishes a video (throws hal::ImageError when it could not be written); nothing for JPEGs.
    void close();
    bool is_video() const { return video_file_; }
    // "OUT (H.264 video, 500 frames)" or "OUT/ (500 JPEGs)".
    std::string summary() const;

  private:
    std::filesystem::path out_;
    std::string codec_;
    int fps_num_, fps_den_;
    bool video_file_;
    std::unique_ptr<VideoWriter> video_;
    long frames_ = 0;
};

}  // namespace facecap::tools
