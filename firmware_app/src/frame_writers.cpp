// The session's optional luma recording: IndexedY4mWriter (training takes, record.frames: y4m) and JpegFrameWriter.
#include "frame_writers.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <tuple>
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

namespace {
std::pair<int, int> fps_fraction(double fps) {
    int num = static_cast<int>(std::lround(fps * 1000.0)), den = 1000;
    if (num <= 0) throw std::invalid_argument("y4m recording: frame rate must be positive");
    const int g = std::gcd(num, den);
    return {num / g, den / g};
}
}  // namespace

IndexedY4mWriter::IndexedY4mWriter(Options options) : opt_(std::move(options)) {
    if (opt_.width <= 0 || opt_.height <= 0) throw std::invalid_argument(opt_.section + ": frame size unknown");
    std::tie(fps_num_, fps_den_) = fps_fraction(opt_.fps);
    if (!opt_.free_bytes) opt_.free_bytes = [](const std::filesystem::path& p) { return session::free_disk_bytes(p); };
}

IndexedY4mWriter::~IndexedY4mWriter() {
    if (csv_fd_ >= 0) ::close(csv_fd_);
}

std::string IndexedY4mWriter::begin(const std::filesystem::path& session_dir) {
    dir_ = opt_.folder.empty() ? session_dir : session_dir / opt_.folder;
    std::filesystem::create_directory(dir_);  // throws filesystem_error naming the path
    writer_ = std::make_unique<hal::Y4mWriter>(dir_ / "frames.y4m", opt_.width, opt_.height, fps_num_, fps_den_,
                                               hal::Y4mWriter::Chroma::mono);
    const std::filesystem::path csv = dir_ / opt_.index_name;
    csv_fd_ = ::open(csv.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (csv_fd_ < 0) throw std::runtime_error(csv.string() + ": cannot create: " + std::strerror(errno));
    static constexpr char kHeader[] = "index,sequence,monotonic_ns,realtime_ns\n";
    if (::write(csv_fd_, kHeader, sizeof kHeader - 1) != static_cast<ssize_t>(sizeof kHeader - 1))
        throw std::runtime_error(csv.string() + ": write failed: " + std::strerror(errno));
    if (opt_.guard_root.empty()) opt_.guard_root = session_dir;
    return frames_file();
}

std::string IndexedY4mWriter::frames_file() const {
    return opt_.folder.empty() ? "frames.y4m" : opt_.folder + "/frames.y4m";
}

bool IndexedY4mWriter::write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) {
    return write_timed(seq, 0, 0, luma, width, height, stride);
}

bool IndexedY4mWriter::write_timed(std::uint64_t seq, std::int64_t mono_ns, std::int64_t real_ns,
                                      const std::uint8_t* luma, int width, int height, int stride) {
    if (!writer_ || csv_fd_ < 0) {
        if (error_.empty()) error_ = opt_.section + ": writer not open";
        return false;
    }
    if (opt_.min_free_bytes > 0 && (!have_guard_time_ || mono_ns >= next_guard_ns_)) {
        have_guard_time_ = true;
        next_guard_ns_ = mono_ns + 1'000'000'000;
        std::uint64_t free = 0;
        try {
            free = opt_.free_bytes(opt_.guard_root);
        } catch (const std::exception& e) {
            error_ = (dir_ / "frames.y4m").string() + ": stopped: " + e.what();
            return false;
        }
        if (free < opt_.min_free_bytes) {
            error_ = (dir_ / "frames.y4m").string() + ": stopped: free space " + std::to_string(free / (1024 * 1024)) +
                     " MiB below sessions.min_free_mib " + std::to_string(opt_.min_free_bytes / (1024 * 1024));
            return false;
        }
    }
    if (width != opt_.width || height != opt_.height) {
        error_ = (dir_ / "frames.y4m").string() + ": frame " + std::to_string(seq) + " is " + std::to_string(width) +
                 "x" + std::to_string(height) + ", the take started with " + std::to_string(opt_.width) + "x" +
                 std::to_string(opt_.height);
        return false;
    }
    try {
        writer_->write(view(luma, width, height, stride));
    } catch (const std::exception& e) {
        error_ = e.what();
        return false;
    }
    const std::string line = std::to_string(index_) + "," + std::to_string(seq) + "," + std::to_string(mono_ns) +
                             "," + std::to_string(real_ns) + "\n";
    if (::write(csv_fd_, line.data(), line.size()) != static_cast<ssize_t>(line.size())) {
        error_ = (dir_ / opt_.index_name).string() + ": write failed: " + std::strerror(errno);
        return false;
    }
    ++index_;
    return true;
}

bool IndexedY4mWriter::sync() {
    if (!writer_) return finished_;
    // What Y4mWriter handed to the kernel becomes durable; its stdio buffer (under one frame) follows at
    // the next sync or at finish, which is why readers use min(index lines, whole frames).
    if (!fsync_path(dir_ / "frames.y4m", false) || ::fsync(csv_fd_) != 0) {
        error_ = (dir_ / "frames.y4m").string() + ": fsync failed: " + std::strerror(errno);
        return false;
    }
    return true;
}

bool IndexedY4mWriter::finish() {
    if (finished_) return true;
    finished_ = true;
    bool ok = true;
    if (writer_) {
        try {
            writer_->close();
        } catch (const std::exception& e) {
            error_ = e.what();
            ok = false;
        }
        writer_.reset();
        ok = fsync_path(dir_ / "frames.y4m", false) && ok;
    }
    if (csv_fd_ >= 0) {
        if (::fsync(csv_fd_) != 0) {
            if (error_.empty()) error_ = (dir_ / opt_.index_name).string() + ": fsync failed: " + std::strerror(errno);
            ok = false;
        }
        ::close(csv_fd_);
        csv_fd_ = -1;
    }
    return fsync_path(dir_, true) && ok;
}

std::vector<std::pair<std::string, std::string>> IndexedY4mWriter::manifest_values() const {
    const std::string index = opt_.folder.empty() ? opt_.index_name : opt_.folder + "/" + opt_.index_name;
    return {{"frames_file", frames_file()},
            {"index_file", index},
            {"width", std::to_string(opt_.width)},
            {"height", std::to_string(opt_.height)},
            {"frames", std::to_string(index_)},
            {"frames_skipped", std::to_string(skipped_)}};
}

std::shared_ptr<session::FrameWriter> make_frame_writer(const std::string& kind, int width, int height,
                                                        double fps) {
    if (kind == "none" || kind.empty()) return nullptr;
    if (kind == "y4m") {
        IndexedY4mWriter::Options o;
        o.width = width;
        o.height = height;
        o.fps = fps;
        o.folder = "";
        o.index_name = "frames_index.csv";
        o.section = "recording";
        return std::make_shared<IndexedY4mWriter>(o);
    }
    if (kind == "jpeg") return std::make_shared<JpegFrameWriter>();
    throw std::invalid_argument("record.frames: '" + kind + "' is not none, jpeg or y4m");
}

}  // namespace facecap::daemon
