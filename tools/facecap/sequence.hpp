// Image sequences for the host tools: DIR/images + DIR/points, a flat folder (IMM layout), a Y4M file, or a
// video file (MP4/MOV/MKV/AVI/WebM, host builds with FFmpeg). Frames: JPEG, PGM/PPM, PNG (host builds with libspng).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "facecap/tracker/landmarks.hpp"

namespace facecap::hal {
class Y4mReader;
}
namespace facecap::tools {
class VideoReader;
}

namespace facecap::tools {

struct SequenceItem {
    std::string stem;                         // e.g. franck_00042, 01-1m, clip_00007
    std::filesystem::path image;              // empty for the frames of a Y4M or video file
    std::optional<std::filesystem::path> landmarks;
    int frame_index = -1;                     // frame number inside a Y4M or video file
};

struct FrameSelection {
    int start = 0, stop = -1, step = 1;       // by position in the sorted stems; stop exclusive, -1 = end
};
// "START:STOP:STEP", "START:STOP", "START:" or "N"; throws std::invalid_argument on a malformed spec.
FrameSelection parse_frames(const std::string& spec);

class Sequence {
public:
    // `path` is a directory (DIR/images + DIR/points, or flat), a .y4m file or a video file. The frames of a Y4M
    // or video file CLIP.ext are stems CLIP_00000, CLIP_00001, ... (the frame numbers) and their landmarks are
    // looked up as points/CLIP_NNNNN.pts (or .asf) next to the file. `list_file` (optional) names stems
    // explicitly, one per line. Throws std::runtime_error naming the path and the problem (also for a video or
    // PNG frames given to a build without FFmpeg or libspng).
    static Sequence open(const std::filesystem::path& path, const FrameSelection& frames,
                         const std::optional<std::filesystem::path>& list_file = std::nullopt);

    const std::vector<SequenceItem>& items() const { return items_; }
    const std::filesystem::path& path() const { return path_; }
    bool is_y4m() const { return kind_ == Kind::Y4m; }
    bool is_video() const { return kind_ == Kind::Video; }
    // Frame rate of a Y4M or video file (its header), 25/1 for image files.
    int fps_num() const { return fps_num_; }
    int fps_den() const { return fps_den_; }

    // The grey frame of an item (throws hal::ImageError on a corrupt file).
    cv::Mat load_image(const SequenceItem& item) const;
    // The item's landmarks in `markup` (default: from the file extension, .asf = imm58, .pts = fgnet68).
    tracker::Landmarks load_landmarks(const SequenceItem& item, std::optional<tracker::Markup> markup,
                                      const cv::Size& image_size) const;

private:
    std::filesystem::path path_;
    enum class Kind { Files, Y4m, Video };
    std::vector<SequenceItem> items_;
    Kind kind_ = Kind::Files;
    int fps_num_ = 25, fps_den_ = 1;
    mutable std::shared_ptr<hal::Y4mReader> y4m_reader_;
    mutable std::shared_ptr<VideoReader> video_reader_;

    cv::Mat load_video_frame(int index) const;
};

// The stems a --list file names, one per line (blank lines and lines starting with '#' skipped), each with
// its line number; throws naming the file when it cannot be read.
std::vector<std::pair<std::string, int>> read_stem_list(const std::filesystem::path& list_file);

// The person an image belongs to: the stem up to its first '-' or '_' ("franck_00042" -> "franck",
// "01-1m" -> "01").
std::string person_of(const std::string& stem);

}  // namespace facecap::tools
