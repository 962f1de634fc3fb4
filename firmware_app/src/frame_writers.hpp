// Luma recording for record.frames: session::FrameWriter implementations on hal's Y4mWriter and write_jpeg.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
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

// "none" -> nullptr, "jpeg", "y4m"; throws std::invalid_argument for anything else.
std::shared_ptr<session::FrameWriter> make_frame_writer(const std::string& kind, int width, int height,
                                                        double fps);

}  // namespace facecap::daemon
