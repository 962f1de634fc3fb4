// Y4mFrameWriter and JpegFrameWriter: the session's optional luma recording.
#include "frame_writers.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

#include <opencv2/core.hpp>

namespace facecap::daemon {

namespace {

bool fsync_path(const std::filesystem::path& p, bool directory) {
    const int fd = ::open(p.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
    if (fd < 0) return false;
    const bool ok = ::fsync(fd) == 0;
    ::close(fd);
    return ok;
}

cv::Mat view(const std::uint8_t* luma, int width, int height, int stride) {
    return cv::Mat(height, width, CV_8UC1, const_cast<std::uint8_t*>(luma), static_cast<std::size_t>(stride));
}

}  // namespace

Y4mFrameWriter::Y4mFrameWriter(int width, int height, double fps) : width_(width), height_(height) {
    // The rate as a fraction with a denominator of 1000 (29.97 -> 29970:1000), reduced.
    fps_num_ = static_cast<int>(std::lround(fps * 1000.0));
    fps_den_ = 1000;
    if (fps_num_ <= 0) throw std::invalid_argument("y4m recording: frame rate must be positive");
    const int g = std::gcd(fps_num_, fps_den_);
    fps_num_ /= g;
    fps_den_ /= g;
}

std::string Y4mFrameWriter::begin(const std::filesystem::path& session_dir) {
    path_ = session_dir / "frames.y4m";
    writer_ = std::make_unique<hal::Y4mWriter>(path_, width_, height_, fps_num_, fps_den_,
                                               hal::Y4mWriter::Chroma::mono);
    return "frames.y4m";
}

bool Y4mFrameWriter::write(std::uint64_t, const std::uint8_t* luma, int width, int height, int stride) {
    if (!writer_) return false;
    try {
        writer_->write(view(luma, width, height, stride));
        return true;
    } catch (const std::exception&) {
        return false;
    }
}

bool Y4mFrameWriter::sync() {
    return writer_ && fsync_path(path_, false);
}

bool Y4mFrameWriter::finish() {
    if (!writer_) return true;
    try {
        writer_->close();
    } catch (const std::exception&) {
        writer_.reset();
        return false;
    }
    writer_.reset();
    return fsync_path(path_, false);
}

JpegFrameWriter::JpegFrameWriter(int quality) : quality_(quality) {}

std::string JpegFrameWriter::begin(const std::filesystem::path& session_dir) {
    dir_ = session_dir / "frames";
    std::filesystem::create_directory(dir_);  // throws filesystem_error naming the path
    return "frames";
}

bool JpegFrameWriter::write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) {
    char name[32];
    std::snprintf(name, sizeof name, "%08llu.jpg", static_cast<unsigned long long>(seq));
    const std::filesystem::path file = dir_ / name;
    try {
        hal::write_jpeg(file, view(luma, width, height, stride), quality_);
    } catch (const std::exception&) {
        return false;
    }
    unsynced_.push_back(file);
    return true;
}

bool JpegFrameWriter::sync() {
    bool ok = true;
    for (const auto& f : unsynced_) ok = fsync_path(f, false) && ok;
    unsynced_.clear();
    return fsync_path(dir_, true) && ok;
}

bool JpegFrameWriter::finish() {
    return sync();
}

std::shared_ptr<session::FrameWriter> make_frame_writer(const std::string& kind, int width, int height,
                                                        double fps) {
    if (kind == "none" || kind.empty()) return nullptr;
    if (kind == "y4m") return std::make_shared<Y4mFrameWriter>(width, height, fps);
    if (kind == "jpeg") return std::make_shared<JpegFrameWriter>();
    throw std::invalid_argument("record.frames: '" + kind + "' is not none, jpeg or y4m");
}

}  // namespace facecap::daemon
