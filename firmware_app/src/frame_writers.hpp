// Luma recording for record.frames: session::FrameWriter implementations on hal's Y4mWriter and write_jpeg.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "facecap/hal/image_io.hpp"
#include "facecap/session/recorder.hpp"

namespace facecap::daemon {

// frames.y4m (mono) in the session folder. sync() fsyncs what Y4mWriter has handed to the kernel (its
// stdio buffer, under one frame, reaches the disk at the next sync or at finish).
class Y4mFrameWriter final : public session::FrameWriter {
  public:
    Y4mFrameWriter(int width, int height, double fps);
    std::string begin(const std::filesystem::path& session_dir) override;
    bool write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) override;
    bool sync() override;
    bool finish() override;

  private:
    int width_, height_, fps_num_, fps_den_;
    std::filesystem::path path_;
    std::unique_ptr<hal::Y4mWriter> writer_;
};

// frames/<seq>.jpg (grey JPEG, quality 90); sync() fsyncs the files written since the last sync and the
// folder.
class JpegFrameWriter final : public session::FrameWriter {
  public:
    explicit JpegFrameWriter(int quality = 90);
    std::string begin(const std::filesystem::path& session_dir) override;
    bool write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) override;
    bool sync() override;
    bool finish() override;

  private:
    int quality_;
    std::filesystem::path dir_;
    std::vector<std::filesystem::path> unsynced_;
};

// A training take's luma (docs/sessions.md, "Training takes"): training/frames.y4m (mono, every frame it
// is given) and training/frames.csv (index,sequence,monotonic_ns,realtime_ns, one write(2) per line, after
// the frame). Both are fsynced at sync() and finish(). Disk guard: every second of capture time the free
// space of `guard_root` is checked; below `min_free_bytes` the write fails with a message naming the file,
// the free space and the guard (the recorder then fails and the take is closed with that error).
class TrainingFrameWriter final : public session::FrameWriter {
  public:
    struct Options {
        int width = 0, height = 0;
        double fps = 25;
        std::filesystem::path guard_root;  // file system to watch ("" = the session folder)
        std::uint64_t min_free_bytes = 0;  // 0: no guard
        std::function<std::uint64_t(const std::filesystem::path&)> free_bytes;  // default statvfs
    };
    explicit TrainingFrameWriter(Options options);
    ~TrainingFrameWriter() override;
    std::string begin(const std::filesystem::path& session_dir) override;
    bool write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) override;
    bool write_timed(std::uint64_t seq, std::int64_t mono_ns, std::int64_t real_ns, const std::uint8_t* luma,
                     int width, int height, int stride) override;
    bool sync() override;
    bool finish() override;
    std::string error() const override { return error_; }
    std::string manifest_section() const override { return "training"; }
    std::vector<std::pair<std::string, std::string>> manifest_values() const override;
    std::uint64_t frames() const { return index_; }
    // Frames whose image never reached the writer (recorder behind); reported in the manifest at close.
    void set_skipped(std::uint64_t n) { skipped_ = n; }

  private:
    Options opt_;
    int fps_num_ = 25, fps_den_ = 1;
    std::filesystem::path dir_;
    std::unique_ptr<hal::Y4mWriter> writer_;
    int csv_fd_ = -1;
    std::uint64_t index_ = 0;
    std::uint64_t skipped_ = 0;
    bool have_guard_time_ = false;
    std::int64_t next_guard_ns_ = 0;
    bool finished_ = false;
    std::string error_;
};

// "none" -> nullptr, "jpeg", "y4m"; throws std::invalid_argument for anything else.
std::shared_ptr<session::FrameWriter> make_frame_writer(const std::string& kind, int width, int height,
                                                        double fps);

}  // namespace facecap::daemon
