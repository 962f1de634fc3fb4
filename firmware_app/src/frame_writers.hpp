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

// Lossless luma with an index: <folder>/frames.y4m (mono, every frame it is given) and <folder>/<index>
// (index,sequence,monotonic_ns,realtime_ns, one write(2) per line, after the frame), both fsynced at sync() and
// finish(); the manifest gets a <section> map naming them (docs/sessions.md). A training take's luma uses the
// defaults (training/frames.y4m, training/frames.csv, section `training`); record.frames: y4m writes
// frames.y4m and frames_index.csv in the session folder (section `recording`), which `facecap replay` reads.
// Disk guard (training takes): every second of capture time the free space of `guard_root` is checked; below
// `min_free_bytes` the write fails with a message naming the file, the free space and the guard (the
// recorder then fails and the take is closed with that error).
class IndexedY4mWriter final : public session::FrameWriter {
  public:
    struct Options {
        int width = 0, height = 0;
        double fps = 25;
        std::filesystem::path guard_root;  // file system to watch ("" = the session folder)
        std::uint64_t min_free_bytes = 0;  // 0: no guard
        std::function<std::uint64_t(const std::filesystem::path&)> free_bytes;  // default statvfs
        std::string folder = "training";      // inside the session folder; "" = the session folder itself
        std::string index_name = "frames.csv";  // the index file beside frames.y4m
        std::string section = "training";     // the manifest map
    };
    explicit IndexedY4mWriter(Options options);
    ~IndexedY4mWriter() override;
    std::string begin(const std::filesystem::path& session_dir) override;
    bool write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) override;
    bool write_timed(std::uint64_t seq, std::int64_t mono_ns, std::int64_t real_ns, const std::uint8_t* luma,
                     int width, int height, int stride) override;
    bool sync() override;
    bool finish() override;
    std::string error() const override { return error_; }
    std::string manifest_section() const override { return opt_.section; }
    std::vector<std::pair<std::string, std::string>> manifest_values() const override;
    std::uint64_t frames() const { return index_; }
    std::string frames_file() const;  // relative to the session folder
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

// "none" -> nullptr, "jpeg", "y4m" (an IndexedY4mWriter in the session folder); throws std::invalid_argument for anything else.
std::shared_ptr<session::FrameWriter> make_frame_writer(const std::string& kind, int width, int height,
                                                        double fps);

}  // namespace facecap::daemon
