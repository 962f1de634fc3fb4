// Video files for the host tools through FFmpeg (libavformat, libavcodec, libswscale): MP4/MOV/MKV/AVI/WebM
// frames read as 8-bit luma, and overlay videos written in colour. Host builds only (FACECAP_HAVE_FFMPEG):
// the unit's package and the cross build of `facecap` never link FFmpeg.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace facecap::tools {

// Whether this build has FFmpeg.
bool video_supported();
// Whether `file` names a video container by its extension (.mp4 .mov .m4v .mkv .avi .webm, any case).
bool is_video_file(const std::filesystem::path& file);
// The message for a video given to a build without FFmpeg ("<file>: ... needs FFmpeg ...").
std::string video_unsupported_message(const std::filesystem::path& file);

// Reads the best video stream of a file frame by frame, in presentation order, as CV_8UC1 luma (GRAY8 frames
// and full-range YUV as they are; limited-range video expanded to 0..255 by libswscale, bit-exact mode).
// Errors throw hal::ImageError naming the file.
class VideoReader {
  public:
    explicit VideoReader(const std::filesystem::path& file);
    ~VideoReader();
    VideoReader(const VideoReader&) = delete;
    VideoReader& operator=(const VideoReader&) = delete;

    // The next frame into `luma`; false at the end of the stream. A packet the decoder refuses throws
    // (that frame counts as read, so the numbering of the frames after it stays the container's).
    bool read(cv::Mat& luma);
    std::int64_t frames_read() const;
    cv::Size size() const;
    // Average frame rate (num/den) from the container, 25/1 when it has none.
    int fps_num() const;
    int fps_den() const;
    // Frames in the video stream, counted by demuxing its packets (one packet per frame in MP4/MOV/MKV/AVI).
    static std::int64_t count_frames(const std::filesystem::path& file);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Writes BGR (CV_8UC3) or grey (CV_8UC1) frames of one size as a video; the container from the extension.
// `codec` names an FFmpeg encoder ("libx264", "mpeg4", "ffv1", ...); empty: H.264 (libx264) when the build's
// libavcodec has it, else MPEG-4 part 2. Odd sizes are padded by a black row/column for 4:2:0 encoders.
class VideoWriter {
  public:
    VideoWriter(const std::filesystem::path& file, cv::Size size, int fps_num, int fps_den,
                const std::string& codec = {});
    ~VideoWriter();
    VideoWriter(const VideoWriter&) = delete;
    VideoWriter& operator=(const VideoWriter&) = delete;

    void write(const cv::Mat& frame);
    // Flushes the encoder and writes the trailer; throws hal::ImageError when the file could not be written.
    // Called by the destructor (which swallows errors), so call it to learn of a full disk.
    void close();
    std::int64_t frames_written() const;
    // The encoder used, e.g. "libx264".
    std::string codec() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace facecap::tools
