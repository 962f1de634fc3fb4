// Image files for the HAL: JPEG (libjpeg-turbo), binary PGM/PPM and Y4M, read as 8-bit luma cv::Mat.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace facecap::hal {

// A bad, missing or unsupported image file. what() is "<file>: <problem>".
class ImageError : public std::runtime_error {
  public:
    ImageError(const std::string& file, const std::string& problem)
        : std::runtime_error(file + ": " + problem), file_(file), problem_(problem) {}
    const std::string& file() const { return file_; }
    const std::string& problem() const { return problem_; }

  private:
    std::string file_;
    std::string problem_;
};

// Largest image any reader accepts (guards allocations against corrupt headers): 2^28 pixels.
inline constexpr std::size_t kMaxImagePixels = std::size_t{1} << 28;

// Reads a JPEG, binary PGM (P5, 8 or 16 bit, scaled to 0..255) or binary PPM (P6, converted to luma with
// BT.601 integer weights Y = (77 R + 150 G + 29 B + 128) >> 8) as CV_8UC1. The format is found from the
// file's magic bytes, not its name. Throws ImageError for a missing, truncated, corrupt or unsupported file.
cv::Mat read_luma(const std::filesystem::path& file);

// The same from bytes in memory; `name` is used in error messages.
cv::Mat decode_luma(const std::uint8_t* data, std::size_t size, const std::string& name);

// JPEG to its Y plane (TJPF_GRAY) as CV_8UC1. Any libjpeg warning (truncated data, corrupt entropy
// stream) is treated as an error: a damaged frame is refused, not half-decoded.
cv::Mat decode_jpeg_luma(const std::uint8_t* data, std::size_t size, const std::string& name);

// Reusable JPEG decoder: keeps its libjpeg-turbo handle, and reuses `out` when it already has the
// right size and type (no allocation per frame for an MJPEG camera). Not thread-safe; one per thread.
class JpegDecoder {
  public:
    JpegDecoder();
    ~JpegDecoder();
    JpegDecoder(const JpegDecoder&) = delete;
    JpegDecoder& operator=(const JpegDecoder&) = delete;
    // Decodes into `out` (CV_8UC1, continuous, width x height of the JPEG). Throws ImageError.
    void decode_luma(const std::uint8_t* data, std::size_t size, const std::string& name, cv::Mat& out);
    // Width and height from the header only. Throws ImageError.
    cv::Size peek_size(const std::uint8_t* data, std::size_t size, const std::string& name);

  private:
    void* handle_;
};

// Encodes CV_8UC1 (grey JPEG) or CV_8UC3 (BGR, 4:2:0) into JPEG bytes; quality 1..100. Views with
// stride are fine. Throws std::invalid_argument for another type or quality out of range.
std::vector<std::uint8_t> encode_jpeg(const cv::Mat& grey_or_bgr, int quality);
// encode_jpeg written to `file`. Throws ImageError when the file cannot be written.
void write_jpeg(const std::filesystem::path& file, const cv::Mat& grey_or_bgr, int quality);
// Binary PGM (P5): CV_8UC1 as maxval 255, CV_16UC1 as maxval 65535 (big-endian samples).
void write_pgm(const std::filesystem::path& file, const cv::Mat& grey);
// Binary PPM (P6) from CV_8UC3 BGR.
void write_ppm(const std::filesystem::path& file, const cv::Mat& bgr);

// The image files (.jpg, .jpeg, .pgm, .ppm, any case) directly in `dir`, sorted by name. Throws
// ImageError when `dir` is not a directory.
std::vector<std::filesystem::path> list_image_files(const std::filesystem::path& dir);

// ---- Y4M (YUV4MPEG2) -----------------------------------------------------------------------------

// The stream header. Only progressive streams are read (I tag p or ?, or absent).
struct Y4mHeader {
    int width = 0;
    int height = 0;
    int fps_num = 25;  // F tag; 25:1 when absent
    int fps_den = 1;
    int aspect_num = 0;  // A tag; 0:0 = unknown
    int aspect_den = 0;
    std::string colorspace = "420jpeg";  // C tag; "420jpeg" when absent
    int bit_depth = 8;                   // 8 or 9..16 from the C tag (e.g. mono16, 420p10)

    double fps() const { return static_cast<double>(fps_num) / fps_den; }
    // Bytes of one frame's payload (all planes) after its FRAME line.
    std::size_t frame_bytes() const;
    std::size_t luma_bytes() const;
};

// Parses a "YUV4MPEG2 ..." header line (without the newline). Throws ImageError naming `name` and the tag.
Y4mHeader parse_y4m_header(const std::string& line, const std::string& name);

// Reads the luma plane of each frame; high bit depths are scaled to 8 bit (v >> (depth - 8)).
class Y4mReader {
  public:
    // Opens and parses the header. Throws ImageError (missing file, not Y4M, bad tag).
    explicit Y4mReader(const std::filesystem::path& file);
    ~Y4mReader();
    Y4mReader(const Y4mReader&) = delete;
    Y4mReader& operator=(const Y4mReader&) = delete;

    const Y4mHeader& header() const { return header_; }
    // Next frame's luma into `luma` (CV_8UC1, reused when it has the size). False at the end of the
    // stream: a clean end, or a cut last frame (a recording stopped mid-frame), then cut() says so and the
    // complete frames before it stay readable. Throws ImageError on a bad FRAME line.
    bool read(cv::Mat& luma);
    // Empty, or what was cut ("frame 12 is cut (4 of 8 bytes)") once read() has met a cut frame.
    const std::string& cut() const { return cut_; }
    // Back to the first frame (for looping).
    void rewind();
    // Frames read since the start or the last rewind.
    std::uint64_t frames_read() const { return frames_read_; }
    const std::filesystem::path& path() const { return path_; }

  private:
    std::filesystem::path path_;
    std::FILE* file_ = nullptr;
    Y4mHeader header_;
    std::int64_t first_frame_offset_ = 0;
    std::uint64_t frames_read_ = 0;
    std::vector<std::uint8_t> scratch_;
    std::string cut_;
};

// Writes 8-bit luma frames as Y4M, either "mono" or "420jpeg" (chroma planes filled with neutral 128).
class Y4mWriter {
  public:
    enum class Chroma { mono, yuv420 };
    Y4mWriter(const std::filesystem::path& file, int width, int height, int fps_num, int fps_den,
              Chroma chroma = Chroma::mono);
    ~Y4mWriter();
    Y4mWriter(const Y4mWriter&) = delete;
    Y4mWriter& operator=(const Y4mWriter&) = delete;

    // Appends one frame; `luma` must be CV_8UC1 of the stream's size (views with stride are fine).
    void write(const cv::Mat& luma);
    // Flushes and closes; throws ImageError if the data could not be written. Called by the destructor
    // (which swallows errors), so call it explicitly to learn of a full disk.
    void close();
    std::uint64_t frames_written() const { return frames_written_; }

  private:
    std::filesystem::path path_;
    std::FILE* file_ = nullptr;
    int width_;
    int height_;
    std::uint64_t frames_written_ = 0;
    std::vector<std::uint8_t> neutral_chroma_;
};

}  // namespace facecap::hal
