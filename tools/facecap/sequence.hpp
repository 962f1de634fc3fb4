// Image sequences for the host tools: DIR/images + DIR/points, a flat folder (IMM layout), or a Y4M file.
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

struct SequenceItem {
    std::string stem;                         // e.g. franck_00042, 01-1m, clip_00007
    std::filesystem::path image;              // empty for Y4M frames
    std::optional<std::filesystem::path> landmarks;
    int y4m_index = -1;                       // frame number inside a Y4M file
};

struct FrameSelection {
    int start = 0, stop = -1, step = 1;       // by position in the sorted stems; stop exclusive, -1 = end
};
// "START:STOP:STEP", "START:STOP", "START:" or "N"; throws std::invalid_argument on a malformed spec.
FrameSelection parse_frames(const std::string& spec);

class Sequence {
public:
    // `path` is a directory (DIR/images + DIR/points, or flat) or a .y4m file. `list_file` (optional) names
    // stems explicitly, one per line. Throws std::runtime_error naming the path and the problem.
    static Sequence open(const std::filesystem::path& path, const FrameSelection& frames,
                         const std::optional<std::filesystem::path>& list_file = std::nullopt);

    const std::vector<SequenceItem>& items() const { return items_; }
    const std::filesystem::path& path() const { return path_; }
    bool is_y4m() const { return y4m_; }

    // The grey frame of an item (throws hal::ImageError on a corrupt file).
    cv::Mat load_image(const SequenceItem& item) const;
    // The item's landmarks in `markup` (default: from the file extension, .asf = imm58, .pts = fgnet68).
    tracker::Landmarks load_landmarks(const SequenceItem& item, std::optional<tracker::Markup> markup,
                                      const cv::Size& image_size) const;

private:
    std::filesystem::path path_;
    std::vector<SequenceItem> items_;
    bool y4m_ = false;
    mutable std::shared_ptr<hal::Y4mReader> y4m_reader_;
};

// The person an image belongs to: the stem up to its first '-' or '_' ("franck_00042" -> "franck",
// "01-1m" -> "01").
std::string person_of(const std::string& stem);

}  // namespace facecap::tools
